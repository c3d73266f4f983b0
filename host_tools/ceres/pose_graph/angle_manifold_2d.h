// Yaw as a 1-D manifold: x + delta wrapped to [-pi, pi), as the core wraps yaw after every step.

#ifndef RANGESLAM_HOST_TOOLS_CERES_POSE_GRAPH_ANGLE_MANIFOLD_2D_H_
#define RANGESLAM_HOST_TOOLS_CERES_POSE_GRAPH_ANGLE_MANIFOLD_2D_H_

#include "ceres/autodiff_manifold.h"
#include "host_tools/ceres/pose_graph/normalize_angle.h"

namespace rangeslam {
namespace host_tools {
namespace ceres {
namespace pose_graph {

class AngleManifold2D {
 public:
  template <typename T>
  bool Plus(const T* x_radians, const T* delta_radians, T* x_plus_delta_radians) const {
    *x_plus_delta_radians = NormalizeAngle(*x_radians + *delta_radians);
    return true;
  }

  template <typename T>
  bool Minus(const T* y_radians, const T* x_radians, T* y_minus_x_radians) const {
    *y_minus_x_radians = NormalizeAngle(*y_radians - *x_radians);
    return true;
  }

  static ::ceres::Manifold* Create() {
    return new ::ceres::AutoDiffManifold<AngleManifold2D, 1, 1>;
  }
};

}  // namespace pose_graph
}  // namespace ceres
}  // namespace host_tools
}  // namespace rangeslam

#endif  // RANGESLAM_HOST_TOOLS_CERES_POSE_GRAPH_ANGLE_MANIFOLD_2D_H_
