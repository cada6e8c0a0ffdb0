#include "mvr/estimators/similarity.h"

#include <Eigen/Geometry>
#include <Eigen/SVD>

namespace mvr {

bool EstimateSim3(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst,
                  Sim3d* dst_from_src) {
  MVR_CHECK(src.size() == dst.size());
  const size_t n = src.size();
  if (n < 3) return false;
  Eigen::Matrix3Xd a(3, n), b(3, n);
  for (size_t i = 0; i < n; ++i) {
    a.col(i) = src[i];
    b.col(i) = dst[i];
  }
  // Reject (nearly) collinear or coincident configurations: the second singular value of the
  // centred source must be a meaningful fraction of the first.
  const Eigen::Vector3d mean = a.rowwise().mean();
  const Eigen::JacobiSVD<Eigen::Matrix3Xd> svd(a.colwise() - mean);
  const Eigen::Vector3d sv = svd.singularValues();
  if (!(sv(0) > 0.0) || sv(1) < 1e-9 * sv(0)) return false;
  const Eigen::Matrix4d T = Eigen::umeyama(a, b, true);
  if (!T.allFinite()) return false;
  const Eigen::Matrix3d sR = T.topLeftCorner<3, 3>();
  const double scale = std::cbrt(sR.determinant());
  if (!(scale > 0.0)) return false;
  Eigen::Quaterniond q(Eigen::Matrix3d(sR / scale));
  q.normalize();
  *dst_from_src = Sim3d(scale, q, T.topRightCorner<3, 1>());
  return true;
}

void Sim3Estimator::Estimate(const std::vector<X>& src, const std::vector<Y>& dst,
                             std::vector<M>* models) {
  Sim3d s;
  if (EstimateSim3(src, dst, &s)) models->push_back(s);
}

void Sim3Estimator::Residuals(const std::vector<X>& src, const std::vector<Y>& dst, const M& model,
                              std::vector<double>* squared_residuals) {
  squared_residuals->resize(src.size());
  for (size_t i = 0; i < src.size(); ++i) {
    (*squared_residuals)[i] = (model * src[i] - dst[i]).squaredNorm();
  }
}

RansacReport<Sim3d> EstimateSim3Robust(const std::vector<Eigen::Vector3d>& src,
                                       const std::vector<Eigen::Vector3d>& dst,
                                       const RansacOptions& options) {
  return Ransac<Sim3Estimator>(options).Estimate(src, dst);
}

}  // namespace mvr
