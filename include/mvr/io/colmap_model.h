// COLMAP sparse models: cameras, images, points3D in the text (.txt) and binary (.bin) forms of
// COLMAP 3.8. Text writes reproduce COLMAP's own layout and 17-digit precision, so a model read and
// written again is identical byte for byte and bit for bit.
#pragma once

#include <string>

#include "mvr/core/reconstruction.h"

namespace mvr {

// Reads DIR/cameras.txt, DIR/images.txt and DIR/points3D.txt (points3D.txt may be missing: a model
// of cameras only). Images listed in images.txt are registered. Throws InputError naming the file,
// line and field of the first malformed entry, or of a broken reference between the files.
Reconstruction ReadColmapText(const std::string& dir);
// Cameras and image poses only (the POINTS2D lines of images.txt skipped, points3D.txt not read):
// what pose scoring needs, a fraction of the time on models with long observation lists.
Reconstruction ReadColmapTextPoses(const std::string& dir);
// Writes the three text files atomically (each through a temporary file). Only registered images
// are written, as COLMAP does.
void WriteColmapText(const std::string& dir, const Reconstruction& reconstruction);

// The binary form (cameras.bin, images.bin, points3D.bin). Errors name the file and byte offset.
Reconstruction ReadColmapBinary(const std::string& dir);
void WriteColmapBinary(const std::string& dir, const Reconstruction& reconstruction);

// Reads whichever form DIR holds (binary when cameras.bin exists, else text).
Reconstruction ReadColmapModel(const std::string& dir);
// True if DIR holds a text or binary model.
bool IsColmapModelDir(const std::string& dir);

}  // namespace mvr
