#include "host_tools/ceres/pose_graph/pose_graph_solver_2d.h"

#include <array>

#include "Eigen/Cholesky"
#include "Eigen/Eigenvalues"
#include "ceres/ceres.h"
#include "host_tools/ceres/pose_graph/angle_manifold_2d.h"
#include "host_tools/ceres/pose_graph/pose_graph_error_2d.h"

namespace rangeslam {
namespace host_tools {
namespace ceres {
namespace pose_graph {

Eigen::Matrix3d PoseGraphSolver2D::SqrtInformation(const double info[6]) {
  Eigen::Matrix3d information;
  information << info[0], info[1], info[2],  //
      info[1], info[3], info[4],             //
      info[2], info[4], info[5];
  const Eigen::LLT<Eigen::Matrix3d> llt(information);
  if (llt.info() == Eigen::Success) {
    return llt.matrixU();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(information);
  const Eigen::Vector3d root = eigen.eigenvalues().cwiseMax(0.0).cwiseSqrt();
  return root.asDiagonal() * eigen.eigenvectors().transpose();
}

PoseGraphSummary2D PoseGraphSolver2D::Solve(const rs_posegraph_t& graph,
                                            std::vector<rs_pose2_t>* poses) const {
  std::vector<std::array<double, 2>> positions(graph.num_poses);
  std::vector<double> yaws(graph.num_poses);
  for (uint32_t i = 0; i < graph.num_poses; ++i) {
    positions[i] = {graph.poses[i].x_m, graph.poses[i].y_m};
    yaws[i] = graph.poses[i].yaw_rad;
  }

  ::ceres::Problem problem;
  ::ceres::LossFunction* huber =
      options_.huber_scale > 0.0 ? new ::ceres::HuberLoss(options_.huber_scale) : nullptr;
  bool huber_used = false;
  ::ceres::Manifold* angle_manifold = AngleManifold2D::Create();
  for (uint32_t k = 0; k < graph.num_edges; ++k) {
    const rs_pg_edge_t& edge = graph.edges[k];
    ::ceres::LossFunction* loss = edge.robust ? huber : nullptr;
    huber_used |= loss != nullptr;
    problem.AddResidualBlock(
        PoseGraphError2D::Create(edge.dx_m, edge.dy_m, edge.dyaw_rad, SqrtInformation(edge.info)),
        loss, positions[edge.from].data(), &yaws[edge.from], positions[edge.to].data(),
        &yaws[edge.to]);
  }
  bool manifold_used = false;
  for (uint32_t i = 0; i < graph.num_poses; ++i) {
    if (problem.HasParameterBlock(&yaws[i])) {
      problem.SetManifold(&yaws[i], angle_manifold);
      manifold_used = true;
    }
  }
  if (!manifold_used) delete angle_manifold;
  if (huber != nullptr && !huber_used) delete huber;
  if (problem.HasParameterBlock(positions[graph.fixed_index].data())) {
    problem.SetParameterBlockConstant(positions[graph.fixed_index].data());
    problem.SetParameterBlockConstant(&yaws[graph.fixed_index]);
  }

  ::ceres::Solver::Options options;
  options.minimizer_type = ::ceres::TRUST_REGION;
  options.trust_region_strategy_type = ::ceres::LEVENBERG_MARQUARDT;
  options.linear_solver_type = ::ceres::SPARSE_NORMAL_CHOLESKY;
  options.max_num_iterations = options_.max_num_iterations;
  options.function_tolerance = options_.function_tolerance;
  options.gradient_tolerance = options_.gradient_tolerance;
  options.parameter_tolerance = options_.parameter_tolerance;
  options.num_threads = options_.num_threads;
  options.logging_type = ::ceres::SILENT;
  ::ceres::Solver::Summary summary;
  ::ceres::Solve(options, &problem, &summary);

  poses->resize(graph.num_poses);
  for (uint32_t i = 0; i < graph.num_poses; ++i) {
    (*poses)[i] = rs_pose2_t{positions[i][0], positions[i][1], yaws[i]};
  }
  PoseGraphSummary2D result;
  result.initial_cost = summary.initial_cost;
  result.final_cost = summary.final_cost;
  // summary.iterations[0] is the evaluation at the initial guess, not a step: count the rest.
  for (size_t i = 1; i < summary.iterations.size(); ++i) {
    ++result.iterations;
    result.successful_steps += summary.iterations[i].step_is_successful ? 1 : 0;
  }
  result.converged = summary.termination_type == ::ceres::CONVERGENCE;
  result.brief_report = summary.BriefReport();
  return result;
}

}  // namespace pose_graph
}  // namespace ceres
}  // namespace host_tools
}  // namespace rangeslam
