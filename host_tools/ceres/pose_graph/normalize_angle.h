// Wraps an angle (double or Jet) to [-pi, pi); the formula of the core's wrap_angle in pgsolve.c.

#ifndef RANGESLAM_HOST_TOOLS_CERES_POSE_GRAPH_NORMALIZE_ANGLE_H_
#define RANGESLAM_HOST_TOOLS_CERES_POSE_GRAPH_NORMALIZE_ANGLE_H_

#include <cmath>

#include "ceres/ceres.h"

namespace rangeslam {
namespace host_tools {
namespace ceres {
namespace pose_graph {

template <typename T>
inline T NormalizeAngle(const T& angle_radians) {
  using std::floor;
  const T two_pi(2.0 * M_PI);
  return angle_radians - two_pi * floor((angle_radians + T(M_PI)) / two_pi);
}

}  // namespace pose_graph
}  // namespace ceres
}  // namespace host_tools
}  // namespace rangeslam

#endif  // RANGESLAM_HOST_TOOLS_CERES_POSE_GRAPH_NORMALIZE_ANGLE_H_
