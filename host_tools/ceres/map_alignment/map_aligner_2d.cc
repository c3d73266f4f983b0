#include "host_tools/ceres/map_alignment/map_aligner_2d.h"

#include <algorithm>
#include <cmath>

#include "ceres/solver.h"
#include "host_tools/ceres/map_alignment/distance_field_cost_functor_2d.h"

namespace rangeslam {
namespace host_tools {
namespace ceres {
namespace map_alignment {
namespace {

::ceres::LossFunction* MakeLoss(RobustLoss loss, double scale_m) {
  if (loss == RobustLoss::kHuber) return new ::ceres::HuberLoss(scale_m);
  return new ::ceres::CauchyLoss(scale_m);
}

}  // namespace

MapAligner2D::MapAligner2D(const MapAlignerOptions2D& options, const DistanceField2D* field,
                           const std::vector<Eigen::Vector2d>& points_m)
    : options_(options), field_(field), centroid_m_(Eigen::Vector2d::Zero()),
      num_points_(static_cast<double>(points_m.size())), pose_{0.0, 0.0, 0.0} {
  if (options_.loss_scales_m.empty()) options_.loss_scales_m.push_back(0.15);
  loss_ = std::make_unique<::ceres::LossFunctionWrapper>(
      MakeLoss(options_.loss, options_.loss_scales_m.back()), ::ceres::TAKE_OWNERSHIP);
  ::ceres::Problem::Options problem_options;
  // One loss shared by every residual block, owned here so its scale can be annealed.
  problem_options.loss_function_ownership = ::ceres::DO_NOT_TAKE_OWNERSHIP;
  problem_ = std::make_unique<::ceres::Problem>(problem_options);
  for (const Eigen::Vector2d& p : points_m) {
    problem_->AddResidualBlock(DistanceFieldCostFunctor2D::CreateAutoDiffCostFunction(field_, p.x(), p.y()),
                               loss_.get(), pose_);
    centroid_m_ += p;
  }
  if (!points_m.empty()) centroid_m_ /= num_points_;
  const size_t stride = std::max<size_t>(
      1, (points_m.size() + options_.search_max_points - 1) / std::max(1, options_.search_max_points));
  for (size_t i = 0; i < points_m.size(); i += stride) search_points_m_.push_back(points_m[i]);
  final_loss_.reset(MakeLoss(options_.loss, options_.loss_scales_m.back()));
}

void MapAligner2D::SetLossScale(double scale_m) {
  loss_->Reset(MakeLoss(options_.loss, scale_m), ::ceres::TAKE_OWNERSHIP);
}

int MapAligner2D::Solve(Pose2D* pose) {
  pose_[0] = pose->x_m;
  pose_[1] = pose->y_m;
  pose_[2] = pose->theta_rad;
  ::ceres::Solver::Options solver_options;
  solver_options.linear_solver_type = ::ceres::DENSE_QR;
  solver_options.max_num_iterations = options_.max_num_iterations;
  solver_options.num_threads = 1;
  solver_options.logging_type = ::ceres::SILENT;
  solver_options.function_tolerance = 1e-10;
  solver_options.gradient_tolerance = 1e-12;
  solver_options.parameter_tolerance = 1e-10;
  ::ceres::Solver::Summary summary;
  ::ceres::Solve(solver_options, problem_.get(), &summary);
  pose->x_m = pose_[0];
  pose->y_m = pose_[1];
  pose->theta_rad = pose_[2];
  return static_cast<int>(summary.iterations.size());
}

double MapAligner2D::Cost(const Pose2D& pose) {
  if (num_points_ == 0.0) return 0.0;
  pose_[0] = pose.x_m;
  pose_[1] = pose.y_m;
  pose_[2] = pose.theta_rad;
  double cost = 0.0;
  problem_->Evaluate(::ceres::Problem::EvaluateOptions(), &cost, nullptr, nullptr, nullptr);
  return cost / num_points_;
}

double MapAligner2D::SearchCost(const Pose2D& pose) const {
  const double c = std::cos(pose.theta_rad), s = std::sin(pose.theta_rad);
  double sum = 0.0;
  double rho[3];
  for (const Eigen::Vector2d& p : search_points_m_) {
    double d;
    field_->Evaluate(c * p.x() - s * p.y() + pose.x_m, s * p.x() + c * p.y() + pose.y_m, &d);
    final_loss_->Evaluate(d * d, rho);
    sum += rho[0];
  }
  return 0.5 * sum / static_cast<double>(search_points_m_.size());
}

AlignmentResult2D MapAligner2D::Anneal(const Pose2D& initial) {
  AlignmentResult2D result;
  result.initial = initial;
  const double final_scale = options_.loss_scales_m.back();
  SetLossScale(final_scale);
  result.initial_cost = Cost(initial);
  Pose2D pose = initial;
  for (double scale : options_.loss_scales_m) {
    SetLossScale(scale);
    result.iterations += Solve(&pose);
  }
  SetLossScale(final_scale);
  result.refined = pose;
  result.final_cost = Cost(pose);
  return result;
}

void MapAligner2D::Search(AlignmentResult2D* result) {
  const double step_m =
      options_.search_step_m > 0.0 ? options_.search_step_m : field_->resolution_m();
  Pose2D pose = result->refined;
  double cost = result->final_cost;
  for (int round = 0; round < options_.max_search_rounds; ++round) {
    // Candidates keep the centroid's image fixed up to the translation offset, so a rotation step
    // does not swing a distant map around the frame origin.
    const double c0 = std::cos(pose.theta_rad), s0 = std::sin(pose.theta_rad);
    const Eigen::Vector2d centroid_gt(c0 * centroid_m_.x() - s0 * centroid_m_.y() + pose.x_m,
                                      s0 * centroid_m_.x() + c0 * centroid_m_.y() + pose.y_m);
    Pose2D best = pose;
    const double start_cost = SearchCost(pose);
    double best_cost = start_cost;
    for (int k = -options_.search_angle_steps; k <= options_.search_angle_steps; ++k) {
      const double theta = pose.theta_rad + k * options_.search_angle_step_rad;
      const double c = std::cos(theta), s = std::sin(theta);
      const Eigen::Vector2d rotated(c * centroid_m_.x() - s * centroid_m_.y(),
                                    s * centroid_m_.x() + c * centroid_m_.y());
      for (int i = -options_.search_radius_cells; i <= options_.search_radius_cells; ++i) {
        for (int j = -options_.search_radius_cells; j <= options_.search_radius_cells; ++j) {
          if (k == 0 && i == 0 && j == 0) continue;
          const Pose2D candidate{centroid_gt.x() + i * step_m - rotated.x(),
                                 centroid_gt.y() + j * step_m - rotated.y(), theta};
          const double candidate_cost = SearchCost(candidate);
          // A relative margin keeps the search from chasing round-off.
          if (candidate_cost < best_cost * (1.0 - 1e-9)) {
            best_cost = candidate_cost;
            best = candidate;
          }
        }
      }
    }
    if (best_cost >= start_cost) break;
    result->iterations += Solve(&best);
    const double refined_cost = Cost(best);
    if (refined_cost >= cost) break;
    pose = best;
    cost = refined_cost;
    ++result->search_improvements;
  }
  result->refined = pose;
  result->final_cost = cost;
}

AlignmentResult2D MapAligner2D::Align(const Pose2D& initial) {
  AlignmentResult2D result = Anneal(initial);
  Search(&result);
  result.refined.theta_rad = NormalizeAngle(result.refined.theta_rad);
  return result;
}

std::vector<AlignmentResult2D> MapAligner2D::AlignAll(const std::vector<Pose2D>& initial) {
  std::vector<AlignmentResult2D> results;
  results.reserve(initial.size());
  for (const Pose2D& pose : initial) results.push_back(Anneal(pose));
  std::vector<size_t> order(results.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&results](size_t a, size_t b) {
    return results[a].final_cost < results[b].final_cost;
  });
  const size_t finalists = std::min(order.size(), static_cast<size_t>(std::max(0, options_.num_finalists)));
  for (size_t k = 0; k < finalists; ++k) Search(&results[order[k]]);
  for (AlignmentResult2D& r : results) r.refined.theta_rad = NormalizeAngle(r.refined.theta_rad);
  return results;
}

}  // namespace map_alignment
}  // namespace ceres
}  // namespace host_tools
}  // namespace rangeslam
