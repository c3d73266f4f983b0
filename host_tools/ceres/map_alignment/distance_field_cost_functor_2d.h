// Point-to-distance-field residual: one SLAM map point, transformed by the SE(2) pose, should land on a
// ground-truth wall, i.e. where the distance field is zero. Residual in metres; the robust loss is
// attached by the caller.

#ifndef RANGESLAM_HOST_TOOLS_CERES_MAP_ALIGNMENT_DISTANCE_FIELD_COST_FUNCTOR_2D_H_
#define RANGESLAM_HOST_TOOLS_CERES_MAP_ALIGNMENT_DISTANCE_FIELD_COST_FUNCTOR_2D_H_

#include "ceres/autodiff_cost_function.h"
#include "host_tools/ceres/map_alignment/distance_field_2d.h"

namespace rangeslam {
namespace host_tools {
namespace ceres {
namespace map_alignment {

class DistanceFieldCostFunctor2D {
 public:
  // BORROWS field for the lifetime of the returned cost function.
  static ::ceres::CostFunction* CreateAutoDiffCostFunction(const DistanceField2D* field, double x_m,
                                                           double y_m) {
    return new ::ceres::AutoDiffCostFunction<DistanceFieldCostFunctor2D, 1 /* residual */,
                                             3 /* pose: x, y, theta */>(
        new DistanceFieldCostFunctor2D(field, x_m, y_m));
  }

  template <typename T>
  bool operator()(const T* const pose, T* residual) const {
    using std::cos;
    using std::sin;
    const T c = cos(pose[2]);
    const T s = sin(pose[2]);
    const T x = c * x_m_ - s * y_m_ + pose[0];
    const T y = s * x_m_ + c * y_m_ + pose[1];
    field_->Evaluate(x, y, &residual[0]);
    return true;
  }

 private:
  DistanceFieldCostFunctor2D(const DistanceField2D* field, double x_m, double y_m)
      : field_(field), x_m_(x_m), y_m_(y_m) {}

  const DistanceField2D* const field_;
  const double x_m_;
  const double y_m_;
};

}  // namespace map_alignment
}  // namespace ceres
}  // namespace host_tools
}  // namespace rangeslam

#endif  // RANGESLAM_HOST_TOOLS_CERES_MAP_ALIGNMENT_DISTANCE_FIELD_COST_FUNCTOR_2D_H_
