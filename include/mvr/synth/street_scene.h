// The street family of synthetic scenes, for cost curves: a straight street whose length grows
// with the number of views (the camera keeps the same spacing, so every view sees about as much
// as in any other member of the family), lined with buildings, lamps and planters on both sides
// and closed by a wall at each end. The camera walks down one lane, turns, walks back along the
// other and turns again to its start (a closed loop, like the walk scene).
//
// A scene file selects it with "generator": "street" (datasets-synthetic/street.json; fields in
// datasets-synthetic/README.md); LoadScene() expands it into an ordinary scene.
#pragma once

#include <cstdint>
#include <string>

namespace mvr {

struct StreetSceneOptions {
  int num_views = 50;
  // false: images named in capture order (an ordered sequence, a closed loop); true: the same
  // route with the image names in a seeded random order (unordered input).
  bool shuffled = false;
  uint64_t seed = 0;          // buildings, their materials, the shuffle
  double view_spacing = 1.0;  // metres between consecutive views along the route
  std::string name;           // "": street-N or street-N-shuffled
  void Check() const;         // throws OptionError
};

// The scene as JSON text in the format of datasets-synthetic/README.md (a "poses" path).
std::string StreetSceneJson(const StreetSceneOptions& options);

}  // namespace mvr
