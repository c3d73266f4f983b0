// Options of the Ceres pose-graph cross-check: the same knobs as rs_pgsolve_config_t, so both
// solvers run with the same iteration limit, tolerances and loss.

#ifndef RANGESLAM_HOST_TOOLS_CERES_POSE_GRAPH_POSE_GRAPH_OPTIONS_2D_H_
#define RANGESLAM_HOST_TOOLS_CERES_POSE_GRAPH_POSE_GRAPH_OPTIONS_2D_H_

namespace rangeslam {
namespace host_tools {
namespace ceres {
namespace pose_graph {

struct PoseGraphOptions2D {
  int max_num_iterations = 100;
  double function_tolerance = 1e-12;
  double gradient_tolerance = 1e-10;
  double parameter_tolerance = 1e-12;
  // ceres::HuberLoss(huber_scale) on edges flagged robust; <= 0: no loss on any edge.
  double huber_scale = 0.0;
  // One thread: the core is single-threaded, so the timing compares like with like.
  int num_threads = 1;
};

}  // namespace pose_graph
}  // namespace ceres
}  // namespace host_tools
}  // namespace rangeslam

#endif  // RANGESLAM_HOST_TOOLS_CERES_POSE_GRAPH_POSE_GRAPH_OPTIONS_2D_H_
