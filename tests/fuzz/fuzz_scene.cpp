// Scene files (datasets-synthetic/*.json), read by ParseScene, with a mesh file the scene may
// name: the input is the scene's JSON, then "\n%%MESH%%\n", then the bytes of mesh.obj, written
// beside the scene (an object {"shape": "mesh", "file": "mesh.obj"} reads it).
#include <cstddef>
#include <cstdint>

#include "fuzz_support.h"
#include "mvr/synth/scene.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace mvr::fuzz;
  const std::vector<std::string> parts =
      SplitParts(std::string(reinterpret_cast<const char*>(data), size), "\n%%MESH%%\n", 2);
  WriteBytes(ScratchPath("mesh.obj"), parts[1]);
  const std::string path = ScratchPath("scene.json");
  try {
    const mvr::SceneDescription scene = mvr::ParseScene(parts[0], path);
    scene.Check();
  } catch (const mvr::InputError& e) {
    ExpectNamesFile(e, ScratchDir());
  }
  return 0;
}
