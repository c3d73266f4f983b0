// Refines rigid SE(2) alignments of a SLAM map's occupied points onto a ground-truth distance field:
// robust (Cauchy or Huber) nonlinear least squares with an annealed loss scale, followed by a small
// neighbourhood search around the refined pose that restarts the solver when a nearby pose is cheaper.

#ifndef RANGESLAM_HOST_TOOLS_CERES_MAP_ALIGNMENT_MAP_ALIGNER_2D_H_
#define RANGESLAM_HOST_TOOLS_CERES_MAP_ALIGNMENT_MAP_ALIGNER_2D_H_

#include <memory>
#include <vector>

#include "Eigen/Core"
#include "ceres/loss_function.h"
#include "ceres/problem.h"
#include "host_tools/ceres/map_alignment/distance_field_2d.h"
#include "host_tools/ceres/map_alignment/pose_2d.h"

namespace rangeslam {
namespace host_tools {
namespace ceres {
namespace map_alignment {

enum class RobustLoss { kCauchy, kHuber };

struct MapAlignerOptions2D {
  RobustLoss loss = RobustLoss::kCauchy;
  // Solved in turn, wide first: the wide scale pulls a coarse hypothesis in, the narrow one ignores
  // clutter. The last one is the scale of the reported cost.
  std::vector<double> loss_scales_m = {0.5, 0.15};
  int max_num_iterations = 50;
  // Neighbourhood search: translations of +-search_radius_cells cells (cell = search_step_m, 0 means
  // the field resolution) times rotations of k * search_angle_step_rad, |k| <= search_angle_steps,
  // about the points' centroid.
  int search_radius_cells = 2;
  double search_step_m = 0.0;
  double search_angle_step_rad = 0.25 * M_PI / 180.0;
  int search_angle_steps = 2;
  int max_search_rounds = 2;
  // Candidate costs of the search are computed on an evenly thinned subset of this many points; a
  // candidate is taken only if the solver from it lowers the cost over all points.
  int search_max_points = 1000;
  // AlignAll: only this many hypotheses, the cheapest after the annealed solve, get the search.
  int num_finalists = 2;
};

struct AlignmentResult2D {
  Pose2D initial;
  Pose2D refined;
  double initial_cost = 0.0;  // mean robust cost per point at the last loss scale
  double final_cost = 0.0;
  int iterations = 0;           // solver iterations over all stages and restarts
  int search_improvements = 0;  // restarts taken from the neighbourhood search
};

class MapAligner2D {
 public:
  // BORROWS field for the aligner's lifetime; copies the points (map frame, metres). Cost: builds
  // one residual block per point.
  MapAligner2D(const MapAlignerOptions2D& options, const DistanceField2D* field,
               const std::vector<Eigen::Vector2d>& points_m);

  MapAligner2D(const MapAligner2D&) = delete;
  MapAligner2D& operator=(const MapAligner2D&) = delete;

  // Refines one hypothesis: the annealed solve, then the neighbourhood search. Deterministic
  // (single-threaded solver). Cost: O(points * iterations + search_max_points * candidates * rounds).
  AlignmentResult2D Align(const Pose2D& initial);

  // The annealed solve of every hypothesis, then the search around the num_finalists cheapest.
  // Results in hypothesis order.
  std::vector<AlignmentResult2D> AlignAll(const std::vector<Pose2D>& initial);

  // Mean robust cost per point at the last loss scale.
  double Cost(const Pose2D& pose);

 private:
  void SetLossScale(double scale_m);
  int Solve(Pose2D* pose);
  AlignmentResult2D Anneal(const Pose2D& initial);
  void Search(AlignmentResult2D* result);
  double SearchCost(const Pose2D& pose) const;

  MapAlignerOptions2D options_;
  const DistanceField2D* field_;
  Eigen::Vector2d centroid_m_;
  double num_points_;
  std::vector<Eigen::Vector2d> search_points_m_;
  std::unique_ptr<::ceres::LossFunction> final_loss_;
  double pose_[3];
  std::unique_ptr<::ceres::LossFunctionWrapper> loss_;
  std::unique_ptr<::ceres::Problem> problem_;
};

}  // namespace map_alignment
}  // namespace ceres
}  // namespace host_tools
}  // namespace rangeslam

#endif  // RANGESLAM_HOST_TOOLS_CERES_MAP_ALIGNMENT_MAP_ALIGNER_2D_H_
