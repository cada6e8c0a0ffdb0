// The sfm stage as one call in memory: from features, matches and the camera options to sparse
// models and a summary (RunMapping, or TriangulateWithKnownPoses against known poses); nothing
// is read or written. The sparse stage's controller (pipeline/sparse_controller.h) reads the
// workspace, calls these and writes WS/sparse/.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "mvr/core/features.h"
#include "mvr/core/reconstruction.h"
#include "mvr/io/match_file.h"
#include "mvr/sfm/global_mapper.h"
#include "mvr/sfm/incremental_mapper.h"
#include "mvr/sfm/partitioned_mapper.h"
#include "mvr/sfm/view_graph_calibration.h"

namespace mvr {

struct CameraOptions {
  std::string model = "SIMPLE_RADIAL";  // COLMAP model name
  // COLMAP parameter order of the model; empty: estimated from the image size (focal
  // 1.2 * max(width, height), principal point at the centre, no distortion) and refined.
  std::vector<double> params;
  bool single_camera = true;  // one camera shared by all images of one size
  // Refine the given intrinsics too (focal length and distortion); estimated ones always are.
  bool refine_intrinsics = false;
  bool refine_principal_point = false;  // also refine the principal point when refining
  // Estimated intrinsics (no params) with refine_principal_point off: one more final bundle
  // adjustment of each finished model that also refines the principal points, kept only if every
  // principal point is determined by the model: its standard deviation in both axes (from the
  // covariance of the solution), as the angle it subtends at the focal length, at most
  // principal_point_max_std_deg. That angle is the rotation error a principal point off by one
  // standard deviation causes. A model whose views all look the same way (a pure translation)
  // cannot tell a shift of the principal point from a rotation of every camera, and keeps the
  // image centre; so does any model where the shift is not resolved this well.
  bool principal_point_if_determined = true;
  double principal_point_max_std_deg = 0.1;
  // Without params: per image name, a focal-length prior in pixels (from EXIF) and a camera
  // group (make, model, focal length): images of one size and one group share a camera, whose
  // focal length starts at the prior instead of the guess. The sparse stage's controller fills
  // both from the images' EXIF when use_exif is set.
  std::map<std::string, double> prior_focal_px;
  std::map<std::string, std::string> camera_group;
  bool use_exif = true;
  void Check() const;
};

// kAuto: the incremental mapper first; when it leaves views of the view graph unregistered or
// the scene falls apart into several models, the global mapper on the same matches too, and
// the global model is kept where ChooseGlobalModel says so (below).
enum class MapperType { kIncremental, kGlobal, kAuto };
const char* MapperTypeName(MapperType type);
bool ParseMapperType(const std::string& name, MapperType* type);

// kAuto: partitioned mapping (partitioned_mapper.h) when the view graph has at least
// partition_min_views connected views. Each cluster is mapped by mapper_type's mapper.
enum class PartitionMode { kOff, kOn, kAuto };
const char* PartitionModeName(PartitionMode mode);
bool ParsePartitionMode(const std::string& name, PartitionMode* mode);

struct MappingOptions {
  CameraOptions camera;
  MapperType mapper_type = MapperType::kAuto;
  IncrementalMapperOptions mapper;
  GlobalMapperOptions global;  // graph, triangulation, filter and BA options follow `mapper`
  bool loop_closing = true;    // false: loop pairs are ignored (a purely sequential mapper)
  // Cameras with neither given intrinsics nor an EXIF prior: focal lengths from the view graph's
  // fundamental matrices where they agree (view_graph_calibration.h), instead of the size-based
  // guess; kAuto then may run the global mapper as with known intrinsics.
  bool calibrate_from_view_graph = true;
  ViewGraphCalibrationOptions calibration;
  PartitionMode partition = PartitionMode::kAuto;
  int partition_min_views = 600;  // measured: 400 views whole, 800 partitioned (README)
  // Partition, overlap and merge options; the merged model's refinement follows `mapper`.
  PartitionedMapperOptions partitioned;
  int num_threads = -1;  // <= 0: all hardware threads
  uint64_t random_seed = 0;
  void Check() const;
};

// What the principal-point adjustment (CameraOptions::principal_point_if_determined) did to one
// model.
struct PrincipalPointRefinement {
  bool tried = false;
  bool kept = false;
  std::string reason;
  struct CameraEntry {
    camera_t camera_id = kInvalidCameraId;
    double cx_before = 0, cy_before = 0, cx = 0, cy = 0;  // pixels
    double std_cx = -1, std_cy = -1;                      // -1: not determined (rank deficient)
  };
  std::vector<CameraEntry> cameras;
  double seconds = 0;  // the trial adjustment, its covariance included
  double seconds_covariance = 0;
};

struct MappingModelSummary {
  size_t num_registered = 0;
  std::vector<std::string> registered;  // image names
  size_t num_points = 0;
  size_t num_observations = 0;
  double mean_track_length = 0;
  double mean_reprojection_error = 0;  // pixels
  std::vector<Camera> cameras;         // the refined intrinsics
  PrincipalPointRefinement principal_point;
};

// Scores against the true cameras when the input has them (rendered scenes); filled by the
// sparse stage's controller.
struct MappingGroundTruthScores {
  bool available = false;
  size_t num_gt_images = 0;
  size_t num_registered = 0;  // of the ground-truth images, in model 0
  double rotation_error_deg_median = 0;
  double center_error_rel_median = 0;  // fraction of the scene extent
  double auc_3deg = 0;
  // Ordered sequences: the last image's centre error after aligning on the first five, as a
  // fraction of the path length.
  double final_drift_rel = 0;
  double final_drift_rotation_deg = 0;
};

struct MappingSummary {
  bool success = false;  // at least one model
  size_t num_images = 0;
  std::string mapper_name = "incremental";  // the mapper whose models were kept
  std::string mapper_reason;                // why (kAuto), for plan and the report
  bool ran_global = false;
  GlobalMapperReport global;
  bool partitioned = false;  // the partitioned mapper ran (its clusters by mapper_name)
  PartitionedMapperReport partition;
  ViewGraphCalibrationReport calibration;  // calibrate_from_view_graph
  std::vector<MappingModelSummary> models;
  std::vector<std::string> unregistered;  // in no model
  MapperReport mapper;
  double seconds_reading = 0;  // the controller: features and matches
  double seconds_mapping = 0;
  double seconds_writing = 0;
  MappingGroundTruthScores ground_truth;  // the controller, when the input has ground truth
  std::vector<std::string> messages;
  std::string ToJson() const;
  std::string Brief() const;
};

struct MappingResult {
  std::vector<Reconstruction> models;  // largest first; only registered images carry poses
  MappingSummary summary;
  // kAuto when both mappers ran: the models of the one not kept.
  std::string alternative_mapper;
  std::vector<Reconstruction> alternative_models;
};

// How this process takes part in a mapping spread over several (the sparse stage of a
// distributed run; the default: the whole mapping here). The clusters of a partitioned mapping
// go to `clusters` (each process maps its share of them with all its threads). A process that
// does not merge (merges false) maps its clusters only and returns no model, and returns at once
// when the view graph is not partitioned.
struct MappingProcess {
  ClusterScheduler clusters;
  bool merges = true;
};

// features[i] belongs to matches.image_names[i] (image id i + 1); only keypoints and image sizes
// are used. Throws InputError for inconsistent input (counts, sizes, camera parameters).
MappingResult RunMapping(const MatchSet& matches, const std::vector<FeatureSet>& features,
                         const MappingOptions& options, const MappingProcess& process = {});

// sparse.mapper auto: whether the global model replaces the incremental models, and why. The
// incremental model is the trusted one where it exists (every image it holds was resected against
// points of three or more views); the global model sees only pairwise rotations, and a
// self-consistent cluster of wrong ones (the mirrored relative poses of near-affine views: long
// focal lengths, a small object) passes every triangle check. So the global model must hold most of
// the largest incremental model's views and agree with it there, and then register more views
// (ties: the lower mean reprojection error against a single model). The global mapper returns one
// component only: incremental models of other components count for them.
struct GlobalModelChoice {
  bool take_global = false;
  std::string reason;
};
GlobalModelChoice ChooseGlobalModel(const std::vector<Reconstruction>& global,
                                    const std::vector<Reconstruction>& incremental);

// Known poses (e.g. from a calibrated rig or a motion-capture system): instead of mapping, the
// images of `known` (matched by name; its cameras and cam_from_world are used as they are) are
// registered, the verified tracks triangulated against them and the points refined with every
// pose held. Images without a known pose are listed as unregistered.
MappingResult TriangulateWithKnownPoses(const MatchSet& matches,
                                        const std::vector<FeatureSet>& features,
                                        const Reconstruction& known, const MappingOptions& options);

// The cameras and unregistered images (keypoints as points2D) the mapper starts from.
Reconstruction MakeMappingInput(const MatchSet& matches, const std::vector<FeatureSet>& features,
                                const CameraOptions& camera);

}  // namespace mvr
