// `mvrecon export WS --format F --out DIR`: a workspace's results in the layouts other tools read.
//
//   nerfstudio   DIR/transforms.json (nerfstudio's dataset format: intrinsics and distortion as
//                camera_model OPENCV, per-frame file_path and camera-to-world transform_matrix in
//                nerfstudio's camera axes: x right, y up, z back), DIR/images/ (the registered
//                images), DIR/sparse_pc.ply (the model's points, nerfstudio's ply_file_path).
//   undistorted  DIR/images/ (each registered image resampled to a PINHOLE camera) and
//                DIR/sparse/0/{cameras,images,points3D}.bin (the model with those cameras and its
//                2-D points undistorted): the layout Gaussian-splatting trainers read.
//   colmap-db    DIR/database.db (COLMAP's SQLite database: cameras, images, keypoints,
//                descriptors, matches, two_view_geometries; io/colmap_database.h) and DIR/images/,
//                so that `colmap mapper --database_path DIR/database.db --image_path DIR/images`
//                goes on from our features and verified matches.
//
// The model exported is WS/sparse/N (N = model_index, 0 = the largest). DIR is written as a
// whole: into a temporary folder merged into DIR when complete (io/atomic_file.h), so a failed
// export leaves DIR as it was.
#pragma once

#include <string>
#include <vector>

#include "mvr/core/bitmap.h"
#include "mvr/core/reconstruction.h"
#include "mvr/pipeline/workspace.h"

namespace mvr {

enum class ExportFormat { kNerfstudio, kUndistorted, kColmapDatabase };
const char* ExportFormatName(ExportFormat format);  // "nerfstudio", "undistorted", "colmap-db"
// false for a name that is none of these
bool ExportFormatFromName(const std::string& name, ExportFormat* format);

struct ExportOptions {
  ExportFormat format = ExportFormat::kNerfstudio;
  std::string out_dir;  // DIR
  int model_index = 0;  // WS/sparse/N
  void Check() const;   // OptionError naming the field
};

struct ExportSummary {
  std::string model_dir;  // the sparse model read ("" for a colmap-db export without a model)
  size_t num_images = 0;  // images written (frames, undistorted images, database images)
  size_t num_cameras = 0;
  size_t num_points3D = 0;
  size_t num_pairs = 0;            // colmap-db: pairs written
  std::vector<std::string> files;  // main outputs, relative to DIR
};

// Reads the workspace and writes DIR (see the file comment). Throws InputError naming the file
// that is missing or malformed (no model WS/sparse/N, an image of the model missing from the
// input's images, no features or matches for colmap-db), OptionError for bad options,
// WriteError when DIR cannot be written.
ExportSummary ExportWorkspace(const Workspace& ws, const ExportOptions& options);

// --- the formats on in-memory data ---------------------------------------------------------

// transforms.json of the registered images of `model`, each as file_path IMAGES_PREFIX/NAME.
// With one camera the intrinsics are at the top of the file, with several on every frame.
// `ply_file_path` is written when not empty.
std::string NerfstudioTransformsJson(const Reconstruction& model, const std::string& images_prefix,
                                     const std::string& ply_file_path);
// nerfstudio's camera-to-world matrix of cam_from_world (camera axes x right, y up, z back).
Eigen::Matrix4d NerfstudioCameraToWorld(const Rigid3d& cam_from_world);

// The PINHOLE camera an image of `camera` is undistorted to: the same size, focal lengths and
// principal point, no distortion.
Camera UndistortedCamera(const Camera& camera);
// Resamples `image`, taken with `camera`, to `pinhole` (bilinear; pixels that fall outside the
// image are black).
BitmapU8 UndistortBitmap(const BitmapU8& image, const Camera& camera, const Camera& pinhole);
// The model with every camera replaced by UndistortedCamera() and every 2-D point moved to where
// that camera sees it; poses, points and tracks unchanged.
Reconstruction UndistortReconstruction(const Reconstruction& model);

}  // namespace mvr
