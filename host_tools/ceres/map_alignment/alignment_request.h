// The request ceres_align reads: one distance field, one point set and every hypothesis, so that a
// single process start refines them all.
//
// Binary layout, little-endian:
//   char[4] magic "RSAL"; uint32 version (1);
//   uint32 width, height; float64 resolution_m, origin_x_m, origin_y_m;
//   uint32 num_points, num_hypotheses;
//   float32 field_m[height][width]   (row 0 = lowest y; node (r, c) at origin + (c, r) * resolution)
//   float64 points_m[num_points][2]  (SLAM map frame)
//   float64 hypotheses[num_hypotheses][3]  (x_m, y_m, theta_rad; p_gt = R p_map + t)

#ifndef RANGESLAM_HOST_TOOLS_CERES_MAP_ALIGNMENT_ALIGNMENT_REQUEST_H_
#define RANGESLAM_HOST_TOOLS_CERES_MAP_ALIGNMENT_ALIGNMENT_REQUEST_H_

#include <cstdint>
#include <istream>
#include <string>
#include <vector>

#include "Eigen/Core"
#include "host_tools/ceres/map_alignment/pose_2d.h"

namespace rangeslam {
namespace host_tools {
namespace ceres {
namespace map_alignment {

struct AlignmentRequest {
  int width = 0;
  int height = 0;
  double resolution_m = 0.0;
  double origin_x_m = 0.0;
  double origin_y_m = 0.0;
  std::vector<double> field_m;
  std::vector<Eigen::Vector2d> points_m;
  std::vector<Pose2D> hypotheses;
};

// Limits that keep a corrupt header from asking for absurd allocations.
constexpr uint32_t kMaxFieldNodes = 200u * 1000u * 1000u;
constexpr uint32_t kMaxPoints = 20u * 1000u * 1000u;
constexpr uint32_t kMaxHypotheses = 100000u;

// FILLS request from the stream. Returns false with a message in *error on a bad magic, version,
// size, truncation or a non-finite value; *request is then unspecified. Cost: O(bytes).
bool ReadAlignmentRequest(std::istream& in, AlignmentRequest* request, std::string* error);

}  // namespace map_alignment
}  // namespace ceres
}  // namespace host_tools
}  // namespace rangeslam

#endif  // RANGESLAM_HOST_TOOLS_CERES_MAP_ALIGNMENT_ALIGNMENT_REQUEST_H_
