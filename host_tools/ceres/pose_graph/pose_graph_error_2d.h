// The residual of one pose-graph edge, as rs_pgsolve.h defines it:
//   e = [R(yaw_a)^T (t_b - t_a) - (dx, dy); wrap(yaw_b - yaw_a - dyaw)],  r = L^T e,  L L^T = info.
// L^T, not L: Ceres's pose_graph_2d example multiplies by L, which weighs e by L^T L instead of
// the information matrix whenever that is not diagonal (ceres-solver issue #449).

#ifndef RANGESLAM_HOST_TOOLS_CERES_POSE_GRAPH_POSE_GRAPH_ERROR_2D_H_
#define RANGESLAM_HOST_TOOLS_CERES_POSE_GRAPH_POSE_GRAPH_ERROR_2D_H_

#include "Eigen/Core"
#include "ceres/autodiff_cost_function.h"
#include "host_tools/ceres/pose_graph/normalize_angle.h"

namespace rangeslam {
namespace host_tools {
namespace ceres {
namespace pose_graph {

class PoseGraphError2D {
 public:
  // sqrt_information: any S with S^T S = information.
  static ::ceres::CostFunction* Create(double dx_m, double dy_m, double dyaw_rad,
                                       const Eigen::Matrix3d& sqrt_information) {
    return new ::ceres::AutoDiffCostFunction<PoseGraphError2D, 3 /* residual */,
                                             2 /* position a */, 1 /* yaw a */,
                                             2 /* position b */, 1 /* yaw b */>(
        new PoseGraphError2D(dx_m, dy_m, dyaw_rad, sqrt_information));
  }

  template <typename T>
  bool operator()(const T* const position_a, const T* const yaw_a, const T* const position_b,
                  const T* const yaw_b, T* residual) const {
    using std::cos;
    using std::sin;
    const T c = cos(*yaw_a);
    const T s = sin(*yaw_a);
    const T dx = position_b[0] - position_a[0];
    const T dy = position_b[1] - position_a[1];
    Eigen::Matrix<T, 3, 1> e;
    e(0) = c * dx + s * dy - T(dx_m_);
    e(1) = -s * dx + c * dy - T(dy_m_);
    e(2) = NormalizeAngle(*yaw_b - *yaw_a - T(dyaw_rad_));
    Eigen::Map<Eigen::Matrix<T, 3, 1>> r(residual);
    r = sqrt_information_.template cast<T>() * e;
    return true;
  }

 private:
  PoseGraphError2D(double dx_m, double dy_m, double dyaw_rad,
                   const Eigen::Matrix3d& sqrt_information)
      : dx_m_(dx_m), dy_m_(dy_m), dyaw_rad_(dyaw_rad), sqrt_information_(sqrt_information) {}

  const double dx_m_;
  const double dy_m_;
  const double dyaw_rad_;
  const Eigen::Matrix3d sqrt_information_;
};

}  // namespace pose_graph
}  // namespace ceres
}  // namespace host_tools
}  // namespace rangeslam

#endif  // RANGESLAM_HOST_TOOLS_CERES_POSE_GRAPH_POSE_GRAPH_ERROR_2D_H_
