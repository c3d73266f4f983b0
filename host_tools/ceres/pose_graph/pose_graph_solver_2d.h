// Ceres solution of a 2D pose graph read by rshost/posegraph_io.h: Levenberg-Marquardt with
// SPARSE_NORMAL_CHOLESKY, the residual of pose_graph_error_2d.h, ceres::HuberLoss on robust edges,
// yaw on the wrapped-angle manifold, the graph's fixed pose held constant.

#ifndef RANGESLAM_HOST_TOOLS_CERES_POSE_GRAPH_POSE_GRAPH_SOLVER_2D_H_
#define RANGESLAM_HOST_TOOLS_CERES_POSE_GRAPH_POSE_GRAPH_SOLVER_2D_H_

#include <string>
#include <vector>

#include "Eigen/Core"
#include "host_tools/ceres/pose_graph/pose_graph_options_2d.h"
#include "rshost/posegraph_io.h"

namespace rangeslam {
namespace host_tools {
namespace ceres {
namespace pose_graph {

struct PoseGraphSummary2D {
  double initial_cost = 0.0;
  double final_cost = 0.0;
  int iterations = 0;  // steps tried, accepted or not, as rs_pgsolve_report_t counts them
  int successful_steps = 0;
  bool converged = false;
  std::string brief_report;
};

class PoseGraphSolver2D {
 public:
  explicit PoseGraphSolver2D(const PoseGraphOptions2D& options) : options_(options) {}

  // BORROWS graph during the call. FILLS *poses with graph.num_poses optimised poses, starting
  // from graph.poses. Cost: one Ceres problem of graph.num_edges residual blocks.
  PoseGraphSummary2D Solve(const rs_posegraph_t& graph, std::vector<rs_pose2_t>* poses) const;

  // An S with S^T S = information (upper triangular Cholesky factor L^T; a symmetric square
  // root through the eigen decomposition when the matrix is only semi-definite).
  static Eigen::Matrix3d SqrtInformation(const double info[6]);

 private:
  const PoseGraphOptions2D options_;
};

}  // namespace pose_graph
}  // namespace ceres
}  // namespace host_tools
}  // namespace rangeslam

#endif  // RANGESLAM_HOST_TOOLS_CERES_POSE_GRAPH_POSE_GRAPH_SOLVER_2D_H_
