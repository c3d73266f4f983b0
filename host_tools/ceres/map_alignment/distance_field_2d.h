// The ground-truth distance field: distances (metres) to the nearest occupied cell on a regular grid,
// bicubically interpolated so that point residuals have smooth derivatives.

#ifndef RANGESLAM_HOST_TOOLS_CERES_MAP_ALIGNMENT_DISTANCE_FIELD_2D_H_
#define RANGESLAM_HOST_TOOLS_CERES_MAP_ALIGNMENT_DISTANCE_FIELD_2D_H_

#include <vector>

#include "ceres/cubic_interpolation.h"

namespace rangeslam {
namespace host_tools {
namespace ceres {
namespace map_alignment {

class DistanceField2D {
 public:
  // Node (row, col) holds the distance at (origin_x_m + col * resolution_m, origin_y_m + row *
  // resolution_m); row 0 is the lowest y. Takes the values by move; width * height of them.
  DistanceField2D(int width, int height, double resolution_m, double origin_x_m, double origin_y_m,
                  std::vector<double> values_m);

  DistanceField2D(const DistanceField2D&) = delete;
  DistanceField2D& operator=(const DistanceField2D&) = delete;

  // Interpolated distance at a world point. Outside the grid the border values continue (Ceres
  // clamps), so far-away points get a constant cost and no gradient. Cost: O(1), 16 node reads.
  template <typename T>
  void Evaluate(const T& x_m, const T& y_m, T* distance_m) const {
    const T col = (x_m - origin_x_m_) * inverse_resolution_;
    const T row = (y_m - origin_y_m_) * inverse_resolution_;
    interpolator_.Evaluate(row, col, distance_m);
  }

  int width() const { return width_; }
  int height() const { return height_; }
  double resolution_m() const { return resolution_m_; }

 private:
  int width_;
  int height_;
  double resolution_m_;
  double inverse_resolution_;
  double origin_x_m_;
  double origin_y_m_;
  std::vector<double> values_m_;
  ::ceres::Grid2D<double, 1> grid_;
  ::ceres::BiCubicInterpolator<::ceres::Grid2D<double, 1>> interpolator_;
};

}  // namespace map_alignment
}  // namespace ceres
}  // namespace host_tools
}  // namespace rangeslam

#endif  // RANGESLAM_HOST_TOOLS_CERES_MAP_ALIGNMENT_DISTANCE_FIELD_2D_H_
