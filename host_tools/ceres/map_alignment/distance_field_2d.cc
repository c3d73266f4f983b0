#include "host_tools/ceres/map_alignment/distance_field_2d.h"

#include <utility>

namespace rangeslam {
namespace host_tools {
namespace ceres {
namespace map_alignment {

DistanceField2D::DistanceField2D(int width, int height, double resolution_m, double origin_x_m,
                                 double origin_y_m, std::vector<double> values_m)
    : width_(width),
      height_(height),
      resolution_m_(resolution_m),
      inverse_resolution_(1.0 / resolution_m),
      origin_x_m_(origin_x_m),
      origin_y_m_(origin_y_m),
      values_m_(std::move(values_m)),
      // The grid borrows values_m_, which is declared before it and never reallocated.
      grid_(values_m_.data(), 0, height, 0, width),
      interpolator_(grid_) {}

}  // namespace map_alignment
}  // namespace ceres
}  // namespace host_tools
}  // namespace rangeslam
