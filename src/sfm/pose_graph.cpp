#include "mvr/sfm/pose_graph.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <algorithm>
#include <cmath>

#include "mvr/core/error.h"
#include "mvr/core/parallel.h"
#include "mvr/core/timer.h"

namespace mvr {

void PoseGraphOptions::Check() const {
  MVR_CHECK_OPTION(max_num_iterations >= 1, "pose_graph.max_num_iterations", "must be >= 1");
}

namespace {

// Node parameters: quaternion (x, y, z, w), translation, log scale. The residual of an edge is
// the error E = M^-1 * S_a * S_b^-1 (identity when the poses agree with the measurement M):
// (log scale of E, rotation of E as angle-axis, translation of E / translation_scale) * weight.
struct Sim3EdgeCost {
  Sim3EdgeCost(const Sim3d& a_from_b, double translation_scale, double weight)
      : m_inv(a_from_b.Inverse()), inv_translation_scale(1.0 / translation_scale), weight(weight) {}

  template <typename T>
  bool operator()(const T* qa, const T* ta, const T* la, const T* qb, const T* tb, const T* lb,
                  T* residuals) const {
    using Quat = Eigen::Quaternion<T>;
    using Vec3 = Eigen::Matrix<T, 3, 1>;
    const Eigen::Map<const Quat> Ra(qa), Rb(qb);
    const Eigen::Map<const Vec3> Ta(ta), Tb(tb);
    // S_a * S_b^-1 = (s_a / s_b, R_a R_b^T, t_a - (s_a / s_b) R_a R_b^T t_b)
    const T log_s_ab = la[0] - lb[0];
    const T s_ab = ceres::exp(log_s_ab);
    const Quat R_ab = Ra * Rb.conjugate();
    const Vec3 t_ab = Ta - s_ab * (R_ab * Tb);
    // E = M^-1 * (S_a S_b^-1)
    const Quat Rm(T(m_inv.rotation.w()), T(m_inv.rotation.x()), T(m_inv.rotation.y()),
                  T(m_inv.rotation.z()));
    const Quat R_e = Rm * R_ab;
    const Vec3 t_e = T(m_inv.scale) * (Rm * t_ab) + m_inv.translation.cast<T>();
    const T log_s_e = log_s_ab + T(std::log(m_inv.scale));
    // Rotation residual: angle-axis of R_e (in the hemisphere w >= 0).
    T q[4] = {R_e.w(), R_e.x(), R_e.y(), R_e.z()};
    if (q[0] < T(0)) {
      for (T& c : q) c = -c;
    }
    T aa[3];
    ceres::QuaternionToAngleAxis(q, aa);
    residuals[0] = T(weight) * log_s_e;
    for (int k = 0; k < 3; ++k) residuals[1 + k] = T(weight) * aa[k];
    for (int k = 0; k < 3; ++k) residuals[4 + k] = T(weight * inv_translation_scale) * t_e[k];
    return true;
  }

  Sim3d m_inv;
  double inv_translation_scale;
  double weight;
};

}  // namespace

PoseGraphSummary OptimizeSim3PoseGraph(const std::vector<PoseGraphEdge>& edges,
                                       const std::set<image_t>& fixed,
                                       const PoseGraphOptions& options,
                                       std::map<image_t, Sim3d>* poses) {
  options.Check();
  Timer timer;
  PoseGraphSummary summary;
  struct Node {
    double q[4], t[3], log_s;
  };
  std::map<image_t, Node> nodes;
  for (const auto& [id, s] : *poses) {
    Node n;
    const Eigen::Quaterniond q = s.rotation.normalized();
    n.q[0] = q.x();
    n.q[1] = q.y();
    n.q[2] = q.z();
    n.q[3] = q.w();
    for (int k = 0; k < 3; ++k) n.t[k] = s.translation[k];
    n.log_s = std::log(s.scale);
    nodes.emplace(id, n);
  }

  double translation_scale = options.translation_scale;
  if (!(translation_scale > 0)) {
    std::vector<double> lengths;
    for (const PoseGraphEdge& e : edges) lengths.push_back(e.a_from_b.translation.norm());
    if (!lengths.empty()) {
      std::nth_element(lengths.begin(), lengths.begin() + lengths.size() / 2, lengths.end());
      translation_scale = lengths[lengths.size() / 2];
    }
    if (!(translation_scale > 0)) translation_scale = 1.0;
  }

  ceres::Problem problem;
  std::set<image_t> used;
  for (const PoseGraphEdge& e : edges) {
    auto a = nodes.find(e.image_id_a), b = nodes.find(e.image_id_b);
    if (a == nodes.end() || b == nodes.end() || e.image_id_a == e.image_id_b) continue;
    auto* cost = new ceres::AutoDiffCostFunction<Sim3EdgeCost, 7, 4, 3, 1, 4, 3, 1>(
        new Sim3EdgeCost(e.a_from_b, translation_scale, e.weight));
    problem.AddResidualBlock(cost, nullptr, a->second.q, a->second.t, &a->second.log_s, b->second.q,
                             b->second.t, &b->second.log_s);
    used.insert(e.image_id_a);
    used.insert(e.image_id_b);
    ++summary.num_edges;
  }
  for (image_t id : used) {
    Node& n = nodes.at(id);
    problem.SetManifold(n.q, new ceres::EigenQuaternionManifold);
    if (fixed.count(id)) {
      problem.SetParameterBlockConstant(n.q);
      problem.SetParameterBlockConstant(n.t);
      problem.SetParameterBlockConstant(&n.log_s);
    }
  }
  summary.num_nodes = used.size();
  if (summary.num_edges == 0) {
    summary.success = true;
    summary.message = "no edges";
    return summary;
  }

  ceres::Solver::Options so;
  so.logging_type = ceres::SILENT;
  so.max_num_iterations = options.max_num_iterations;
  so.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  so.num_threads = ResolveNumThreads(options.num_threads);
  so.function_tolerance = 1e-10;
  so.parameter_tolerance = 1e-10;
  ceres::Solver::Summary cs;
  ceres::Solve(so, &problem, &cs);
  summary.num_iterations = std::max(0, static_cast<int>(cs.iterations.size()) - 1);
  summary.initial_cost = cs.initial_cost;
  summary.final_cost = cs.final_cost;
  summary.message = cs.message;
  bool finite = std::isfinite(cs.final_cost);
  for (const auto& [id, n] : nodes) {
    for (double v : n.q) finite &= std::isfinite(v);
    for (double v : n.t) finite &= std::isfinite(v);
    finite &= std::isfinite(n.log_s);
  }
  summary.success = cs.IsSolutionUsable() && finite;
  if (summary.success) {
    for (auto& [id, s] : *poses) {
      const Node& n = nodes.at(id);
      s.rotation = Eigen::Quaterniond(n.q[3], n.q[0], n.q[1], n.q[2]).normalized();
      s.translation = Eigen::Vector3d(n.t[0], n.t[1], n.t[2]);
      s.scale = std::exp(n.log_s);
    }
  }
  summary.seconds = timer.ElapsedSeconds();
  return summary;
}

}  // namespace mvr
