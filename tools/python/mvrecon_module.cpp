// The Python module `mvrecon`: a thin layer like the CLI. Each function converts its arguments,
// calls the library function the matching subcommand calls, and converts the result back; the
// library's exceptions reach Python with their messages unchanged.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "mvr/core/error.h"
#include "mvr/core/reconstruction.h"
#include "mvr/eval/pose_metrics.h"
#include "mvr/features/extraction.h"
#include "mvr/io/bitmap_io.h"
#include "mvr/io/colmap_model.h"
#include "mvr/matching/descriptor_matcher.h"
#include "mvr/matching/two_view_geometry.h"
#include "mvr/pipeline/reconstruct.h"
#include "mvr/pipeline/stage_results.h"

namespace py = pybind11;

namespace mvr {
namespace {

// Python's exception classes of mvr::Error and its kinds (created once, at import).
PyObject* g_error = nullptr;
PyObject* g_input_error = nullptr;
PyObject* g_option_error = nullptr;

void TranslateErrors(std::exception_ptr p) {
  // The most derived kind first: OptionError and InputError are kinds of Error.
  try {
    if (p) std::rethrow_exception(p);
  } catch (const OptionError& e) {
    PyErr_SetString(g_option_error, e.what());
  } catch (const InputError& e) {
    PyErr_SetString(g_input_error, e.what());
  } catch (const Error& e) {
    PyErr_SetString(g_error, e.what());
  }
}

// One stage report as a dict: report.json's fields, the result split into its two sections.
py::dict StageReportToDict(const StageReport& r) {
  py::dict counts, errors;
  for (const ResultValue& v : ResultValues(r.result)) {
    py::dict& section = v.section == ResultSection::kCounts ? counts : errors;
    switch (v.kind) {
      case ResultValue::Kind::kInteger:
        section[v.name.c_str()] = static_cast<int64_t>(v.value);
        break;
      case ResultValue::Kind::kFlag:
        section[v.name.c_str()] = v.value != 0.0;
        break;
      case ResultValue::Kind::kReal:
        section[v.name.c_str()] = v.value;
        break;
    }
  }
  py::dict d;
  d["name"] = r.name;
  d["status"] = StageStatusName(r.status);
  d["reason"] = r.reason;
  d["seconds"] = r.seconds;
  d["peak_memory_mb"] = r.peak_memory_mb;
  d["counts"] = counts;
  d["errors"] = errors;
  d["warnings"] = r.warnings;
  return d;
}

py::list PyReconstruct(const std::string& input, const std::string& out, const py::object& config,
                       int threads, uint64_t seed, const std::vector<std::string>& only,
                       const std::string& from, const std::vector<std::string>& skip, bool force,
                       const std::string& camera_model, const std::string& camera_params,
                       const std::string& masks) {
  ReconstructOptions o;
  o.input = input;
  o.workspace = out;
  if (!config.is_none()) {
    // The dict goes through the config file's parser and option registry as JSON text, so that a
    // key or value is accepted or refused with the same message as in a --config file.
    o.config_text = py::module_::import("json").attr("dumps")(config).cast<std::string>();
    o.config_file = "config";
  }
  o.num_threads = threads;
  o.seed = seed;
  o.pipeline.only = only;
  o.pipeline.from = from;
  o.pipeline.skip = skip;
  o.pipeline.force = force;
  o.camera_model = camera_model;
  o.camera_params = camera_params;
  o.masks_dir = masks;
  ReconstructResult result;
  {
    py::gil_scoped_release release;
    result = mvr::Reconstruct(o);
  }
  py::list reports;
  for (const StageReport& r : result.reports) reports.append(StageReportToDict(r));
  return reports;
}

py::list Cameras(const Reconstruction& rec) {
  py::list cameras;
  for (const auto& [id, c] : rec.Cameras()) {
    py::dict d;
    d["camera_id"] = id;
    d["model"] = std::string(c.ModelName());
    d["width"] = c.width;
    d["height"] = c.height;
    d["params"] = py::array_t<double>(static_cast<py::ssize_t>(c.params.size()), c.params.data());
    cameras.append(d);
  }
  return cameras;
}

py::list Images(const Reconstruction& rec) {
  py::list images;
  for (const auto& [id, im] : rec.Images()) {
    const Eigen::Quaterniond& q = im.cam_from_world.rotation;
    const Eigen::Vector3d& t = im.cam_from_world.translation;
    const double qvec[4] = {q.w(), q.x(), q.y(), q.z()};  // COLMAP's order
    py::array_t<double> cam_from_world({3, 4});
    const Eigen::Matrix<double, 3, 4> m = im.cam_from_world.ToMatrix();
    auto view = cam_from_world.mutable_unchecked<2>();
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 4; ++c) view(r, c) = m(r, c);
    }
    py::dict d;
    d["image_id"] = id;
    d["name"] = im.name;
    d["camera_id"] = im.camera_id;
    d["registered"] = im.registered;
    d["qvec"] = py::array_t<double>(4, qvec);
    d["tvec"] = py::array_t<double>(3, t.data());
    d["cam_from_world"] = cam_from_world;
    const auto n = static_cast<py::ssize_t>(im.points2D.size());
    py::array_t<double> xy({n, py::ssize_t{2}});
    py::array_t<int64_t> point3D_ids(n);
    auto xy_view = xy.mutable_unchecked<2>();
    auto id_view = point3D_ids.mutable_unchecked<1>();
    for (py::ssize_t i = 0; i < n; ++i) {
      const Point2D& p = im.points2D[i];
      xy_view(i, 0) = p.xy.x();
      xy_view(i, 1) = p.xy.y();
      id_view(i) = p.HasPoint3D() ? static_cast<int64_t>(p.point3D_id) : -1;
    }
    d["points2D"] = xy;
    d["point3D_ids"] = point3D_ids;
    d["num_points2D"] = im.points2D.size();
    d["num_points3D"] = im.NumPoints3D();
    images.append(d);
  }
  return images;
}

// The points in id order: ids (N), xyz (N,3), colors (N,3) uint8, errors (N), track lengths (N).
py::dict Points(const Reconstruction& rec) {
  const auto n = static_cast<py::ssize_t>(rec.NumPoints3D());
  py::array_t<uint64_t> ids(n);
  py::array_t<double> xyz({n, py::ssize_t{3}});
  py::array_t<uint8_t> colors({n, py::ssize_t{3}});
  py::array_t<double> errors(n);
  py::array_t<int64_t> track_lengths(n);
  auto id_view = ids.mutable_unchecked<1>();
  auto xyz_view = xyz.mutable_unchecked<2>();
  auto color_view = colors.mutable_unchecked<2>();
  auto error_view = errors.mutable_unchecked<1>();
  auto track_view = track_lengths.mutable_unchecked<1>();
  py::list tracks;
  py::ssize_t i = 0;
  for (const auto& [id, p] : rec.Points3D()) {
    py::array_t<int64_t> track({static_cast<py::ssize_t>(p.track.size()), py::ssize_t{2}});
    auto track_elements = track.mutable_unchecked<2>();
    for (size_t k = 0; k < p.track.size(); ++k) {
      track_elements(k, 0) = p.track[k].image_id;
      track_elements(k, 1) = p.track[k].point2D_idx;
    }
    tracks.append(track);
    id_view(i) = id;
    for (int k = 0; k < 3; ++k) {
      xyz_view(i, k) = p.xyz[k];
      color_view(i, k) = p.color[k];
    }
    error_view(i) = p.error;
    track_view(i) = static_cast<int64_t>(p.track.size());
    ++i;
  }
  py::dict d;
  d["ids"] = ids;
  d["xyz"] = xyz;
  d["colors"] = colors;
  d["errors"] = errors;
  d["track_lengths"] = track_lengths;
  d["tracks"] = tracks;
  return d;
}

// --- building a Reconstruction from Python ---------------------------------------------------
// Every argument is checked before the model changes, so that a bad one is an OptionError naming
// it (as the CLI names a bad option) and leaves the model as it was.

using DoubleArray = py::array_t<double, py::array::c_style | py::array::forcecast>;
using Int64Array = py::array_t<int64_t, py::array::c_style | py::array::forcecast>;

void AddCameraFromPython(Reconstruction* rec, camera_t camera_id, const std::string& model,
                         int width, int height, const std::vector<double>& params) {
  if (camera_id == kInvalidCameraId || rec->HasCamera(camera_id)) {
    throw OptionError("camera_id", std::to_string(camera_id) + " is " +
                                       (rec->HasCamera(camera_id) ? "taken" : "not a valid id"));
  }
  Camera c;
  c.camera_id = camera_id;
  c.model_id = CameraModelIdFromName(model);
  if (c.model_id == CameraModelId::kInvalid) {
    throw OptionError("model", "unknown camera model " + model);
  }
  if (width <= 0 || height <= 0) throw OptionError("width", "the image size must be positive");
  c.width = width;
  c.height = height;
  c.params = params;
  std::string why;
  if (!c.VerifyParams(&why)) throw OptionError("params", why);
  rec->AddCamera(c);
}

// qvec (w, x, y, z, COLMAP's order; normalised here) and tvec of cam_from_world.
Rigid3d PoseFromArrays(const DoubleArray& qvec, const DoubleArray& tvec) {
  if (qvec.size() != 4) throw OptionError("qvec", "expected 4 numbers (w, x, y, z)");
  if (tvec.size() != 3) throw OptionError("tvec", "expected 3 numbers");
  const double* q = qvec.data();
  const double* t = tvec.data();
  Eigen::Quaterniond rotation(q[0], q[1], q[2], q[3]);
  if (!(rotation.norm() > 1e-12) || !std::isfinite(rotation.norm())) {
    throw OptionError("qvec", "not a rotation (zero or non-finite)");
  }
  rotation.normalize();
  return Rigid3d(rotation, Eigen::Vector3d(t[0], t[1], t[2]));
}

void AddImageFromPython(Reconstruction* rec, image_t image_id, const std::string& name,
                        camera_t camera_id, const py::object& qvec, const py::object& tvec,
                        const py::object& points2D) {
  if (image_id == kInvalidImageId || rec->HasImage(image_id)) {
    throw OptionError("image_id", std::to_string(image_id) + " is " +
                                      (rec->HasImage(image_id) ? "taken" : "not a valid id"));
  }
  if (name.empty()) throw OptionError("name", "an image needs a name");
  if (rec->FindImageWithName(name)) throw OptionError("name", "\"" + name + "\" is taken");
  if (!rec->HasCamera(camera_id)) {
    throw OptionError("camera_id", "no camera " + std::to_string(camera_id));
  }
  if (qvec.is_none() != tvec.is_none()) {
    throw OptionError(qvec.is_none() ? "qvec" : "tvec", "give both qvec and tvec, or neither");
  }
  Image im;
  im.image_id = image_id;
  im.name = name;
  im.camera_id = camera_id;
  if (!qvec.is_none()) {
    im.cam_from_world = PoseFromArrays(qvec.cast<DoubleArray>(), tvec.cast<DoubleArray>());
    im.registered = true;
  }
  if (!points2D.is_none()) {
    const auto xy = points2D.cast<DoubleArray>();
    if (xy.ndim() != 2 || xy.shape(1) != 2) {
      throw OptionError("points2D", "expected an array of shape (N, 2)");
    }
    const auto v = xy.unchecked<2>();
    im.points2D.resize(xy.shape(0));
    for (py::ssize_t i = 0; i < xy.shape(0); ++i) im.points2D[i].xy = {v(i, 0), v(i, 1)};
  }
  rec->AddImage(im);
}

// A track as a (K, 2) array of (image_id, point2D_idx); `what` names it in errors.
Track TrackFromArray(const Reconstruction& rec, const Int64Array& a, const std::string& what) {
  if (a.ndim() != 2 || a.shape(1) != 2 || a.shape(0) < 1) {
    throw OptionError(what, "expected an array of shape (K, 2) of (image_id, point2D_idx), K >= 1");
  }
  Track track(a.shape(0));
  const auto v = a.unchecked<2>();
  for (size_t k = 0; k < track.size(); ++k) {
    const std::string element = what + " row " + std::to_string(k);
    if (v(k, 0) <= 0 || !rec.HasImage(static_cast<image_t>(v(k, 0)))) {
      throw OptionError(element, "no image " + std::to_string(v(k, 0)));
    }
    const Image& im = rec.GetImage(static_cast<image_t>(v(k, 0)));
    if (v(k, 1) < 0 || v(k, 1) >= static_cast<int64_t>(im.points2D.size())) {
      throw OptionError(element, "image " + std::to_string(v(k, 0)) + " has no 2-D point " +
                                     std::to_string(v(k, 1)));
    }
    if (im.points2D[v(k, 1)].HasPoint3D()) {
      throw OptionError(element, "the 2-D point already observes point " +
                                     std::to_string(im.points2D[v(k, 1)].point3D_id));
    }
    for (size_t j = 0; j < k; ++j) {
      if (track[j].image_id == v(k, 0) && track[j].point2D_idx == v(k, 1)) {
        throw OptionError(element, "the same 2-D point twice");
      }
    }
    track[k].image_id = static_cast<image_t>(v(k, 0));
    track[k].point2D_idx = static_cast<point2D_t>(v(k, 1));
  }
  return track;
}

// Points from (N, 3) positions, a list of N tracks and optional (N, 3) uint8 colours; the new ids.
py::array_t<uint64_t> AddPointsFromPython(Reconstruction* rec, const DoubleArray& xyz,
                                          const py::list& tracks, const py::object& colors) {
  if (xyz.ndim() != 2 || xyz.shape(1) != 3) {
    throw OptionError("xyz", "expected an array of shape (N, 3)");
  }
  const auto n = xyz.shape(0);
  if (static_cast<py::ssize_t>(tracks.size()) != n) {
    throw OptionError("tracks", "expected " + std::to_string(n) + " tracks, one per point");
  }
  py::array_t<uint8_t, py::array::c_style | py::array::forcecast> rgb;
  if (!colors.is_none()) {
    rgb = colors.cast<py::array_t<uint8_t, py::array::c_style | py::array::forcecast>>();
    if (rgb.ndim() != 2 || rgb.shape(0) != n || rgb.shape(1) != 3) {
      throw OptionError("colors", "expected a uint8 array of shape (N, 3) like xyz");
    }
  }
  // All tracks checked against the model and against each other before any point is added.
  std::vector<Track> parsed(n);
  std::vector<std::pair<image_t, point2D_t>> used;
  for (py::ssize_t i = 0; i < n; ++i) {
    parsed[i] =
        TrackFromArray(*rec, tracks[i].cast<Int64Array>(), "tracks[" + std::to_string(i) + "]");
    for (const TrackElement& e : parsed[i]) used.emplace_back(e.image_id, e.point2D_idx);
  }
  std::sort(used.begin(), used.end());
  const auto dup = std::adjacent_find(used.begin(), used.end());
  if (dup != used.end()) {
    throw OptionError("tracks", "image " + std::to_string(dup->first) + "'s 2-D point " +
                                    std::to_string(dup->second) + " is in two tracks");
  }
  const auto p = xyz.unchecked<2>();
  py::array_t<uint64_t> ids(n);
  auto id_view = ids.mutable_unchecked<1>();
  for (py::ssize_t i = 0; i < n; ++i) {
    Color color = Color::Zero();
    if (rgb.size() > 0) color = {rgb.at(i, 0), rgb.at(i, 1), rgb.at(i, 2)};
    id_view(i) = rec->AddPoint3D({p(i, 0), p(i, 1), p(i, 2)}, parsed[i], color);
  }
  return ids;
}

void WriteModel(const Reconstruction& rec, const std::string& path, bool binary) {
  if (binary) {
    WriteColmapBinary(path, rec);
  } else {
    WriteColmapText(path, rec);
  }
}

py::dict StatisticsToDict(const Statistics& s) {
  py::dict d;
  d["mean"] = s.mean;
  d["median"] = s.median;
  d["p90"] = s.p90;
  d["max"] = s.max;
  d["count"] = s.count;
  return d;
}

// CompareModels (`mvrecon compare-models`) with its fields as a dict.
py::dict Evaluate(const Reconstruction& estimated, const Reconstruction& truth, bool robust,
                  double robust_threshold, uint64_t seed) {
  ModelComparisonOptions o;
  o.robust_alignment = robust;
  o.robust_threshold = robust_threshold;
  o.random_seed = seed;
  ModelComparison c;
  {
    py::gil_scoped_release release;
    c = CompareModels(truth, estimated, o);
  }
  py::list images;
  for (const ImagePoseError& e : c.images) {
    py::dict d;
    d["name"] = e.name;
    d["registered"] = e.registered;
    d["rotation_error_deg"] = e.rotation_error_deg;
    d["center_error"] = e.center_error;
    d["center_error_rel"] = e.center_error_rel;
    images.append(d);
  }
  py::dict auc;
  for (size_t i = 0; i < c.auc.size() && i < c.auc_thresholds_deg.size(); ++i) {
    auc[py::float_(c.auc_thresholds_deg[i])] = c.auc[i];
  }
  py::dict d;
  d["num_gt_images"] = c.num_gt_images;
  d["num_registered"] = c.num_registered;
  d["registration_rate"] = c.registration_rate;
  d["extent"] = c.extent;
  d["aligned"] = c.aligned;
  d["num_alignment_inliers"] = c.num_alignment_inliers;
  d["rotation_error_deg"] = StatisticsToDict(c.rotation_error_deg);
  d["center_error"] = StatisticsToDict(c.center_error);
  d["center_error_rel"] = StatisticsToDict(c.center_error_rel);
  d["auc"] = auc;
  d["images"] = images;
  d["json"] = ModelComparisonToJson(c);
  return d;
}

// The options dict as the config's "features" section (same parser, same registry, same errors).
std::string SectionText(const char* section, const py::object& options) {
  if (options.is_none()) return std::string();
  py::dict config;
  config[section] = options;
  return py::module_::import("json").attr("dumps")(config).cast<std::string>();
}

py::array_t<uint8_t> ReadImage(const std::string& path, int channels) {
  const BitmapU8 b = ReadBitmap(path, channels);
  std::vector<py::ssize_t> shape = {b.height, b.width};
  if (b.channels != 1) shape.push_back(b.channels);
  py::array_t<uint8_t> a(shape);
  std::copy(b.data.begin(), b.data.end(), a.mutable_data());
  return a;
}

py::dict ExtractImageFeatures(
    const py::array_t<uint8_t, py::array::c_style | py::array::forcecast>& image,
    const py::object& options) {
  ReconstructOptions ro;
  ro.config_text = SectionText("features", options);
  if (!ro.config_text.empty()) ro.config_file = "options";
  const FeatureOptions o = FeatureStageOptions(ro);
  const bool rgb = image.ndim() == 3 && image.shape(2) == 3;
  if (image.ndim() != 2 && !rgb) {
    throw OptionError("image", "expected a uint8 array of shape (H, W) or (H, W, 3)");
  }
  BitmapU8 gray(static_cast<int>(image.shape(1)), static_cast<int>(image.shape(0)), 1);
  if (rgb) {
    const cv::Mat in(gray.height, gray.width, CV_8UC3, const_cast<uint8_t*>(image.data()));
    cv::Mat out(gray.height, gray.width, CV_8UC1, gray.data.data());
    cv::cvtColor(in, out, cv::COLOR_RGB2GRAY);
  } else {
    std::copy(image.data(), image.data() + gray.data.size(), gray.data.begin());
  }
  FeatureSet f;
  {
    py::gil_scoped_release release;
    f = ExtractFeatures(gray, o);
  }
  const auto n = static_cast<py::ssize_t>(f.keypoints.size());
  py::array_t<float> keypoints({n, py::ssize_t{4}});
  auto k = keypoints.mutable_unchecked<2>();
  for (py::ssize_t i = 0; i < n; ++i) {
    const Keypoint& p = f.keypoints[i];
    k(i, 0) = p.x;
    k(i, 1) = p.y;
    k(i, 2) = p.scale;
    k(i, 3) = p.orientation;
  }
  const auto dim = static_cast<py::ssize_t>(f.descriptors.cols());
  py::array_t<uint8_t> descriptors({n, dim});
  if (n * dim > 0) std::copy_n(f.descriptors.data(), n * dim, descriptors.mutable_data());
  py::dict d;
  d["detector"] = f.detector;
  d["width"] = f.image_width;
  d["height"] = f.image_height;
  d["keypoints"] = keypoints;
  d["descriptors"] = descriptors;
  return d;
}

FeatureDescriptors ToDescriptors(
    const py::array_t<uint8_t, py::array::c_style | py::array::forcecast>& a, const char* name) {
  if (a.ndim() != 2) throw OptionError(name, "expected a uint8 array of shape (N, D)");
  FeatureDescriptors d(a.shape(0), a.shape(1));
  if (d.size() > 0) std::copy_n(a.data(), d.size(), d.data());
  return d;
}

py::array_t<uint32_t> MatchFeatures(
    const py::array_t<uint8_t, py::array::c_style | py::array::forcecast>& descriptors1,
    const py::array_t<uint8_t, py::array::c_style | py::array::forcecast>& descriptors2,
    const py::object& options, const py::object& max_ratio, const py::object& max_distance,
    const py::object& cross_check) {
  const FeatureDescriptors d1 = ToDescriptors(descriptors1, "descriptors1");
  const FeatureDescriptors d2 = ToDescriptors(descriptors2, "descriptors2");
  if (d1.rows() > 0 && d2.rows() > 0 && d1.cols() != d2.cols()) {
    throw OptionError("descriptors2", "descriptors of another length than descriptors1's");
  }
  // The keyword arguments are keys of the section like the dict's (they win over it).
  py::dict section;
  if (!options.is_none()) section = py::dict(options);
  if (!max_ratio.is_none()) section["max_ratio"] = max_ratio;
  if (!max_distance.is_none()) section["max_distance"] = max_distance;
  if (!cross_check.is_none()) section["cross_check"] = cross_check;
  ReconstructOptions ro;
  if (section.size() > 0) {
    ro.config_text = SectionText("matching", section);
    ro.config_file = "options";
  }
  const MatcherOptions o = MatchingStageOptions(ro).matcher;
  FeatureMatches matches;
  {
    py::gil_scoped_release release;
    matches = MatchDescriptors(d1, d2, o);
  }
  py::array_t<uint32_t> out({static_cast<py::ssize_t>(matches.size()), py::ssize_t{2}});
  auto v = out.mutable_unchecked<2>();
  for (size_t i = 0; i < matches.size(); ++i) {
    v(i, 0) = matches[i].idx1;
    v(i, 1) = matches[i].idx2;
  }
  return out;
}

template <int Rows, int Cols>
py::array_t<double> ToArray(const Eigen::Matrix<double, Rows, Cols>& m) {
  py::array_t<double> a({py::ssize_t{Rows}, py::ssize_t{Cols}});
  auto v = a.mutable_unchecked<2>();
  for (int r = 0; r < Rows; ++r) {
    for (int c = 0; c < Cols; ++c) v(r, c) = m(r, c);
  }
  return a;
}

// A camera dict as Reconstruction.cameras gives it (model, width, height, params): known
// intrinsics; or (width, height): intrinsics guessed as the matching stage guesses them.
Camera ToCamera(const py::object& o, const char* name, bool* known) {
  if (py::isinstance<py::dict>(o)) {
    const py::dict d = o.cast<py::dict>();
    Camera c;
    c.camera_id = 1;
    c.model_id = CameraModelIdFromName(d["model"].cast<std::string>());
    if (c.model_id == CameraModelId::kInvalid) {
      throw OptionError(name, "unknown camera model " + d["model"].cast<std::string>());
    }
    c.width = d["width"].cast<int>();
    c.height = d["height"].cast<int>();
    c.params = d["params"].cast<std::vector<double>>();
    std::string why;
    if (!c.VerifyParams(&why)) throw OptionError(name, why);
    *known = true;
    return c;
  }
  const auto size = o.cast<std::pair<int, int>>();
  *known = false;
  return GuessCamera(size.first, size.second);
}

std::vector<Keypoint> ToKeypoints(
    const py::array_t<double, py::array::c_style | py::array::forcecast>& a, const char* name) {
  if (a.ndim() != 2 || a.shape(1) < 2) {
    throw OptionError(name, "expected an array of shape (N, 2) or more columns (x, y first)");
  }
  std::vector<Keypoint> k(a.shape(0));
  const auto v = a.unchecked<2>();
  for (size_t i = 0; i < k.size(); ++i) {
    k[i].x = static_cast<float>(v(i, 0));
    k[i].y = static_cast<float>(v(i, 1));
  }
  return k;
}

// EstimateTwoViewGeometry, as the matching stage verifies a pair: calibrated when both cameras
// are known.
py::dict TwoViewGeometryOfPair(
    const py::array_t<double, py::array::c_style | py::array::forcecast>& keypoints1,
    const py::array_t<double, py::array::c_style | py::array::forcecast>& keypoints2,
    const py::array_t<int64_t, py::array::c_style | py::array::forcecast>& matches,
    const py::object& camera1, const py::object& camera2, double max_error_px, int min_num_inliers,
    uint64_t seed) {
  bool known1 = false, known2 = false;
  const Camera c1 = ToCamera(camera1, "camera1", &known1);
  const Camera c2 = ToCamera(camera2, "camera2", &known2);
  const std::vector<Keypoint> k1 = ToKeypoints(keypoints1, "keypoints1");
  const std::vector<Keypoint> k2 = ToKeypoints(keypoints2, "keypoints2");
  if (matches.ndim() != 2 || matches.shape(1) != 2) {
    throw OptionError("matches", "expected an array of shape (M, 2)");
  }
  FeatureMatches m(matches.shape(0));
  const auto mv = matches.unchecked<2>();
  for (size_t i = 0; i < m.size(); ++i) {
    if (mv(i, 0) < 0 || mv(i, 0) >= static_cast<int64_t>(k1.size()) || mv(i, 1) < 0 ||
        mv(i, 1) >= static_cast<int64_t>(k2.size())) {
      throw OptionError("matches", "row " + std::to_string(i) + " names a missing keypoint");
    }
    m[i].idx1 = static_cast<point2D_t>(mv(i, 0));
    m[i].idx2 = static_cast<point2D_t>(mv(i, 1));
  }
  TwoViewGeometryOptions o;
  o.max_error_px = max_error_px;
  o.min_num_inliers = min_num_inliers;
  o.random_seed = seed;
  o.Check();
  TwoViewGeometry g;
  TwoViewGeometryReport report;
  {
    py::gil_scoped_release release;
    g = EstimateTwoViewGeometry(c1, c2, known1 && known2, k1, k2, m, o, &report);
  }
  py::array_t<uint32_t> inliers(
      {static_cast<py::ssize_t>(g.inlier_matches.size()), py::ssize_t{2}});
  auto iv = inliers.mutable_unchecked<2>();
  for (size_t i = 0; i < g.inlier_matches.size(); ++i) {
    iv(i, 0) = g.inlier_matches[i].idx1;
    iv(i, 1) = g.inlier_matches[i].idx2;
  }
  py::dict d;
  d["config"] = TwoViewConfigName(g.config);
  d["F"] = ToArray<3, 3>(g.F);
  d["E"] = ToArray<3, 3>(g.E);
  d["H"] = ToArray<3, 3>(g.H);
  d["cam2_from_cam1"] = ToArray<3, 4>(g.cam2_from_cam1.ToMatrix());
  d["tri_angle_deg"] = g.tri_angle_deg;
  d["num_raw_matches"] = g.num_raw_matches;
  d["inlier_matches"] = inliers;
  d["num_inliers_F"] = report.num_inliers_F;
  d["num_inliers_E"] = report.num_inliers_E;
  d["num_inliers_H"] = report.num_inliers_H;
  return d;
}

}  // namespace
}  // namespace mvr

PYBIND11_MODULE(mvrecon, m) {
  using namespace mvr;
  m.doc() = "mvrecon: multi-view reconstruction (the library behind the mvrecon command)";

  g_error = PyErr_NewException("mvrecon.Error", PyExc_RuntimeError, nullptr);
  g_input_error = PyErr_NewException("mvrecon.InputError", g_error, nullptr);
  // An option error is also a ValueError: a caller's bad argument, as Python spells it.
  py::tuple option_bases = py::make_tuple(py::handle(g_error), py::handle(PyExc_ValueError));
  g_option_error = PyErr_NewException("mvrecon.OptionError", option_bases.ptr(), nullptr);
  if (g_option_error == nullptr) throw py::error_already_set();
  m.attr("Error") = py::handle(g_error);
  m.attr("InputError") = py::handle(g_input_error);
  m.attr("OptionError") = py::handle(g_option_error);
  py::register_exception_translator(&TranslateErrors);

  m.def("reconstruct", &PyReconstruct, py::arg("input"), py::arg("out"),
        py::arg("config") = py::none(), py::arg("threads") = -1, py::arg("seed") = 0,
        py::arg("only") = std::vector<std::string>(), py::arg("from_") = "",
        py::arg("skip") = std::vector<std::string>(), py::arg("force") = false,
        py::arg("camera_model") = "", py::arg("camera_params") = "", py::arg("masks") = "",
        "Runs `mvrecon reconstruct INPUT --out OUT` with the stage options of `config` (a dict "
        "laid out as a --config file); returns the stage reports as dicts (name, status, reason, "
        "seconds, peak_memory_mb, counts, errors, warnings).");

  py::class_<Reconstruction>(m, "Reconstruction",
                             "A sparse model: cameras, images and 3-D points (copies as "
                             "lists, dicts and numpy arrays).")
      .def(py::init<>())
      .def_property_readonly("cameras", &Cameras,
                             "list of dicts: camera_id, model, width, height, params")
      .def_property_readonly("images", &Images,
                             "list of dicts: image_id, name, camera_id, registered, qvec (w, x, "
                             "y, z), tvec, cam_from_world (3x4), num_points2D, num_points3D")
      .def_property_readonly(
          "points3D", [](const Reconstruction& r) { return py::object(Points(r)["xyz"]); },
          "(N, 3) float64 positions, in point-id order")
      .def_property_readonly("points", &Points,
                             "dict of arrays in point-id order: ids, xyz, colors (N, 3) uint8, "
                             "errors (px), track_lengths")
      .def("add_camera", &AddCameraFromPython, py::arg("camera_id"), py::arg("model"),
           py::arg("width"), py::arg("height"), py::arg("params"),
           "Adds a camera: a COLMAP model name (PINHOLE, SIMPLE_RADIAL, OPENCV, ...) and its "
           "parameters in COLMAP's order.")
      .def("add_image", &AddImageFromPython, py::arg("image_id"), py::arg("name"),
           py::arg("camera_id"), py::arg("qvec") = py::none(), py::arg("tvec") = py::none(),
           py::arg("points2D") = py::none(),
           "Adds an image of a camera; registered with the pose cam_from_world = (qvec (w, x, y, "
           "z), tvec) when both are given; points2D (N, 2) in pixels, COLMAP's convention.")
      .def("add_points3D", &AddPointsFromPython, py::arg("xyz"), py::arg("tracks"),
           py::arg("colors") = py::none(),
           "Adds points: xyz (N, 3), tracks a list of N (K, 2) arrays of (image_id, "
           "point2D_idx), colors (N, 3) uint8. Returns the new point ids.")
      .def(
          "add_point3D",
          [](Reconstruction* rec, const DoubleArray& xyz, const Int64Array& track,
             const std::vector<int>& color) {
            if (xyz.size() != 3) throw OptionError("xyz", "expected 3 numbers");
            if (color.size() != 3) throw OptionError("color", "expected 3 numbers 0-255");
            const Track t = TrackFromArray(*rec, track, "track");
            Color c;
            for (int k = 0; k < 3; ++k) {
              if (color[k] < 0 || color[k] > 255) throw OptionError("color", "outside 0-255");
              c[k] = static_cast<uint8_t>(color[k]);
            }
            return rec->AddPoint3D({xyz.data()[0], xyz.data()[1], xyz.data()[2]}, t, c);
          },
          py::arg("xyz"), py::arg("track"), py::arg("color") = std::vector<int>{0, 0, 0},
          "Adds one point (track a (K, 2) array of (image_id, point2D_idx)); returns its id.")
      .def("update_point_errors", &Reconstruction::UpdatePointErrors,
           "Recomputes every point's mean reprojection error (points['errors']).")
      .def("num_cameras", &Reconstruction::NumCameras)
      .def("num_images", &Reconstruction::NumImages)
      .def("num_reg_images", &Reconstruction::NumRegImages)
      .def("num_points3D", &Reconstruction::NumPoints3D)
      .def("mean_reprojection_error", &Reconstruction::ComputeMeanReprojectionError)
      .def("mean_track_length", &Reconstruction::ComputeMeanTrackLength)
      .def("__repr__", [](const Reconstruction& r) {
        return "<mvrecon.Reconstruction: " + std::to_string(r.NumCameras()) + " cameras, " +
               std::to_string(r.NumRegImages()) + " of " + std::to_string(r.NumImages()) +
               " images registered, " + std::to_string(r.NumPoints3D()) + " points>";
      });

  m.def("read_model", &ReadColmapModel, py::arg("path"),
        "Reads a COLMAP model folder (binary when cameras.bin exists, else text).");
  m.def("write_model", &WriteModel, py::arg("reconstruction"), py::arg("path"),
        py::arg("binary") = false, "Writes a COLMAP model folder (text, or binary).");
  m.def("read_image", &ReadImage, py::arg("path"), py::arg("channels") = 0,
        "Reads an image file as the pipeline does: (H, W) uint8 for channels=1, (H, W, 3) RGB for "
        "3, as stored for 0.");
  m.def("extract_features", &ExtractImageFeatures, py::arg("image"),
        py::arg("options") = py::none(),
        "Features of one image ((H, W) uint8, or (H, W, 3) RGB converted by OpenCV's RGB2GRAY) "
        "with the features stage's options (a dict laid out as the config's \"features\" "
        "section): dict of keypoints (N, 4) float32 x, y, scale, orientation and descriptors "
        "(N, 128) uint8.");
  m.def("match_features", &MatchFeatures, py::arg("descriptors1"), py::arg("descriptors2"),
        py::arg("options") = py::none(), py::arg("max_ratio") = py::none(),
        py::arg("max_distance") = py::none(), py::arg("cross_check") = py::none(),
        "Matches two descriptor sets ((N, D) uint8) with the matching stage's matcher options (a "
        "dict laid out as the config's \"matching\" section: matcher, max_ratio, max_distance, "
        "cross_check; the keyword arguments override its keys): (M, 2) uint32 index pairs, "
        "sorted by the first.");
  m.def("two_view_geometry", &TwoViewGeometryOfPair, py::arg("keypoints1"), py::arg("keypoints2"),
        py::arg("matches"), py::arg("camera1"), py::arg("camera2"),
        py::arg("max_error_px") = TwoViewGeometryOptions().max_error_px,
        py::arg("min_num_inliers") = TwoViewGeometryOptions().min_num_inliers, py::arg("seed") = 0,
        "Verifies a pair as the matching stage does: keypoints (N, 2+) x, y first; matches (M, 2); "
        "cameras as dicts of Reconstruction.cameras (known intrinsics: calibrated) or (width, "
        "height) (guessed). Returns config, F, E, H, cam2_from_cam1 (3x4), tri_angle_deg, "
        "inlier_matches (K, 2) and the inlier counts of each model.");
  m.def("evaluate", &Evaluate, py::arg("estimated"), py::arg("truth"), py::arg("robust") = false,
        py::arg("robust_threshold") = ModelComparisonOptions().robust_threshold,
        py::arg("seed") = 0,
        "Scores an estimated model against ground truth as `mvrecon compare-models` does.");
}
