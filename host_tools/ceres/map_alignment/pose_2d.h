// A rigid 2D transform (x_m, y_m, theta_rad): p_gt = R(theta) * p_map + (x, y).

#ifndef RANGESLAM_HOST_TOOLS_CERES_MAP_ALIGNMENT_POSE_2D_H_
#define RANGESLAM_HOST_TOOLS_CERES_MAP_ALIGNMENT_POSE_2D_H_

#include <cmath>

namespace rangeslam {
namespace host_tools {
namespace ceres {
namespace map_alignment {

struct Pose2D {
  double x_m = 0.0;
  double y_m = 0.0;
  double theta_rad = 0.0;
};

// Wraps an angle to [-pi, pi).
inline double NormalizeAngle(double angle_rad) {
  const double two_pi = 2.0 * M_PI;
  double a = std::fmod(angle_rad + M_PI, two_pi);
  if (a < 0.0) a += two_pi;
  return a - M_PI;
}

}  // namespace map_alignment
}  // namespace ceres
}  // namespace host_tools
}  // namespace rangeslam

#endif  // RANGESLAM_HOST_TOOLS_CERES_MAP_ALIGNMENT_POSE_2D_H_
