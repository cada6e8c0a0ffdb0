// The workspace: one folder per reconstruction, shared by all stages. Every stage reads only the
// workspace (and its options) and writes only its own folder, so the planner can tell from the
// folders what is done (see stage.h).
//
//   WORKSPACE/
//     images/            input images (copied or rendered); NAME is the path below images/
//     masks/             optional object masks, masks/NAME or masks/NAME.png (non-zero = object)
//     gt/                optional ground truth: COLMAP text model of the true cameras
//                        (cameras.txt, images.txt, points3D.txt), depth/NAME.pfm, mesh.ply,
//                        stereo_pairs.txt, disparity/NAME.pfm
//     known_poses/       optional COLMAP model of known camera poses (folder input): the sparse
//                        stage triangulates against them instead of mapping
//     manifest.json      what the input provides (masks, stereo pairs, closed loop, known
//                        intrinsics, ordered sequence): read by the planner
//     features/NAME.feat per-image keypoints and descriptors (io/feature_file.h)
//     matches/           verified matches and two-view geometries of the image pairs
//     sparse/            the SfM model as a COLMAP text model (sparse/0, sparse/1, ... when the
//                        scene falls apart into several models) and sparse/points.ply
//     stereo/            per pair: disparity and depth PFM, colour-mapped PNG; fused.ply
//     hull/              hull.ply and hull.json
//     report.json        per stage: time, peak memory, counts, errors against ground truth
//     report.html        the same for people, with pictures
// Each stage folder holds a stamp.json written last, when the stage finished (stage.h).
//     .mvrecon           marker: mvrecon made (or was told to adopt) this folder
//     .mvrecon.lock      held by the run writing the workspace (pid, host, since)
//
// The input folders (images/, masks/, gt/, manifest.json, stereo_pairs.txt) may live elsewhere:
// `mvrecon reconstruct` renders a scene into WORKSPACE/scene/ or reads a user's image folder in
// place, and records where in WORKSPACE/input.json, which Workspace::Open() reads back.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "mvr/core/error.h"

namespace mvr {

// Image files below dir (recursively: png, jpg, jpeg, bmp, tif, tiff, pgm, ppm), as names
// relative to dir, sorted. Throws InputError when dir is not a folder. Entries whose status
// cannot be read (a symlink loop, a dangling link) are left out, and listed in `unreadable` as
// "NAME: why" when given.
std::vector<std::string> ListImageFiles(const std::string& dir,
                                        std::vector<std::string>* unreadable = nullptr);

// What the input of a workspace is; input.json spells it as InputKindName() does.
enum class InputKind {
  kScene,      // a scene file, rendered into WORKSPACE/scene/
  kFolder,     // the user's folder of images (or a dataset layout), read in place
  kWorkspace,  // the input folders are below the workspace itself
};
const char* InputKindName(InputKind kind);  // "scene", "folder", "workspace"
// false for a name that is none of these
bool InputKindFromName(const std::string& name, InputKind* kind);

// Where the input of a workspace is.
struct WorkspaceInput {
  InputKind kind = InputKind::kWorkspace;
  std::string source;  // the scene file or the folder given by the user
  std::string images_dir, masks_dir, gt_dir, manifest_path, stereo_pairs_path;
  // The input layout below `dir`: dir/images, dir/masks, dir/gt, dir/manifest.json,
  // dir/stereo_pairs.txt.
  static WorkspaceInput Below(const std::string& dir);
};

class Workspace {
 public:
  // Input layout below the root (WorkspaceInput::Below(root)).
  explicit Workspace(std::string root);
  Workspace(std::string root, WorkspaceInput input);
  // Reads root/input.json if it exists (else the input is below the root). Throws InputError for
  // a malformed input.json.
  static Workspace Open(const std::string& root);
  // Writes root/input.json (atomically).
  void SaveInput() const;

  const std::string& root() const { return root_; }
  const WorkspaceInput& input() const { return input_; }
  std::string ImagesDir() const { return input_.images_dir; }
  std::string MasksDir() const { return input_.masks_dir; }
  std::string GtDir() const { return input_.gt_dir; }
  std::string ManifestPath() const { return input_.manifest_path; }
  std::string StereoPairsPath() const { return input_.stereo_pairs_path; }
  std::string SceneDir() const { return Path("scene"); }  // where a scene is rendered
  std::string FeaturesDir() const { return Path("features"); }
  std::string MatchesDir() const { return Path("matches"); }
  std::string SparseDir() const { return Path("sparse"); }
  std::string StereoDir() const { return Path("stereo"); }
  std::string HullDir() const { return Path("hull"); }
  std::string ReportJsonPath() const { return Path("report.json"); }
  std::string ReportHtmlPath() const { return Path("report.html"); }

  // features/NAME.feat for the image NAME (NAME may contain sub-folders).
  std::string FeaturePath(const std::string& image_name) const;
  // features/debug/NAME.png: the keypoints of the image NAME drawn.
  std::string FeatureDebugPath(const std::string& image_name) const;
  // The image names of the workspace's feature files (every features/NAME.feat), sorted.
  std::vector<std::string> ListFeatureImages() const;
  std::string MatchFilePath() const { return Path("matches/matches.bin"); }
  std::string MatchSummaryPath() const { return Path("matches/summary.json"); }
  // matches/debug/NAME1--NAME2.png (sub-folders of the names flattened).
  std::string MatchDebugPath(const std::string& name1, const std::string& name2) const;
  // PICTURE.json beside the debug picture PICTURE.png: what it shows (totals and how many of them
  // are drawn), read by report.html for the picture's caption.
  static std::string DebugPictureInfoPath(const std::string& picture_path);
  std::string SparseSummaryPath() const { return Path("sparse/summary.json"); }
  // root/relative
  std::string Path(const std::string& relative) const;
  // Creates the root folder if needed; throws Error if that fails.
  void Create() const;

 private:
  std::string root_;
  WorkspaceInput input_;
};

// Another live run holds the workspace (the CLI exits 2); what() names its pid, host and start.
class WorkspaceBusyError : public Error {
 public:
  using Error::Error;
};

// Holds ROOT/.mvrecon.lock while it lives: an exclusive flock(2) on the file, which records the
// holder's pid, host and start time for the message of a second run. The kernel releases the
// lock when its process dies, however it dies, so a lock file left by a killed run is stale by
// construction and is taken over (taken_over() says whose it was). The file is removed on
// release.
class WorkspaceLock {
 public:
  // Throws WorkspaceBusyError when a live process holds it, Error when it cannot be created.
  explicit WorkspaceLock(const std::string& root);
  ~WorkspaceLock();
  WorkspaceLock(const WorkspaceLock&) = delete;
  WorkspaceLock& operator=(const WorkspaceLock&) = delete;
  const std::string& path() const { return path_; }
  // "" or the holder of the stale lock taken over, e.g. "pid 123 on host h since 2026-...Z".
  const std::string& taken_over() const { return taken_over_; }

 private:
  std::string path_;
  int fd_ = -1;
  std::string taken_over_;
};

// Makes root the workspace of a run that writes it, or refuses with OptionError (field "out"):
//   * never `/`, the home folder ($HOME) or a top-level system folder (/usr, /etc, /tmp, ...);
//   * creates root if needed and takes its lock (WorkspaceLock; WorkspaceBusyError if held);
//   * a folder that is not empty must carry mvrecon's marker (ROOT/.mvrecon) or be a
//     workspace of an older mvrecon (input.json, report.json or a stage's stamp.json); any other
//     non-empty folder is the user's and is refused unless allow_foreign (--force, or a folder
//     named with --workspace), and even then
//     mvrecon removes only files it wrote itself (stage.h);
//   * writes the marker.
// The returned lock is held until it is destroyed.
std::unique_ptr<WorkspaceLock> ClaimWorkspace(const std::string& root, bool allow_foreign);

}  // namespace mvr
