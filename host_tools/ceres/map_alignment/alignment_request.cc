#include "host_tools/ceres/map_alignment/alignment_request.h"

#include <cmath>
#include <cstring>

namespace rangeslam {
namespace host_tools {
namespace ceres {
namespace map_alignment {
namespace {

// The build targets little-endian hosts only (x86_64, aarch64), so fields are read as they lie.
template <typename T>
bool ReadValues(std::istream& in, T* values, size_t count) {
  in.read(reinterpret_cast<char*>(values), static_cast<std::streamsize>(count * sizeof(T)));
  return static_cast<size_t>(in.gcount()) == count * sizeof(T);
}

bool Fail(std::string* error, const std::string& message) {
  *error = message;
  return false;
}

}  // namespace

bool ReadAlignmentRequest(std::istream& in, AlignmentRequest* request, std::string* error) {
  char magic[4];
  uint32_t version = 0;
  if (!ReadValues(in, magic, 4) || std::memcmp(magic, "RSAL", 4) != 0) {
    return Fail(error, "not an alignment request (bad magic)");
  }
  if (!ReadValues(in, &version, 1) || version != 1) {
    return Fail(error, "unsupported alignment request version " + std::to_string(version));
  }
  uint32_t size[2];
  double geometry[3];
  uint32_t counts[2];
  if (!ReadValues(in, size, 2) || !ReadValues(in, geometry, 3) || !ReadValues(in, counts, 2)) {
    return Fail(error, "truncated request header");
  }
  if (size[0] < 4 || size[1] < 4 || static_cast<uint64_t>(size[0]) * size[1] > kMaxFieldNodes) {
    return Fail(error, "distance field size out of range");
  }
  if (!(geometry[0] > 0.0) || !std::isfinite(geometry[0]) || !std::isfinite(geometry[1]) ||
      !std::isfinite(geometry[2])) {
    return Fail(error, "distance field resolution/origin invalid");
  }
  if (counts[0] > kMaxPoints || counts[1] > kMaxHypotheses) {
    return Fail(error, "too many points or hypotheses");
  }
  request->width = static_cast<int>(size[0]);
  request->height = static_cast<int>(size[1]);
  request->resolution_m = geometry[0];
  request->origin_x_m = geometry[1];
  request->origin_y_m = geometry[2];

  const size_t nodes = static_cast<size_t>(size[0]) * size[1];
  std::vector<float> field(nodes);
  if (!ReadValues(in, field.data(), nodes)) return Fail(error, "truncated distance field");
  request->field_m.resize(nodes);
  for (size_t i = 0; i < nodes; ++i) {
    if (!std::isfinite(field[i])) return Fail(error, "non-finite distance field value");
    request->field_m[i] = field[i];
  }

  std::vector<double> points(2 * static_cast<size_t>(counts[0]));
  if (!ReadValues(in, points.data(), points.size())) return Fail(error, "truncated points");
  request->points_m.resize(counts[0]);
  for (size_t i = 0; i < counts[0]; ++i) {
    if (!std::isfinite(points[2 * i]) || !std::isfinite(points[2 * i + 1])) {
      return Fail(error, "non-finite point");
    }
    request->points_m[i] = Eigen::Vector2d(points[2 * i], points[2 * i + 1]);
  }

  std::vector<double> poses(3 * static_cast<size_t>(counts[1]));
  if (!ReadValues(in, poses.data(), poses.size())) return Fail(error, "truncated hypotheses");
  request->hypotheses.resize(counts[1]);
  for (size_t i = 0; i < counts[1]; ++i) {
    for (int k = 0; k < 3; ++k) {
      if (!std::isfinite(poses[3 * i + k])) return Fail(error, "non-finite hypothesis");
    }
    request->hypotheses[i] = Pose2D{poses[3 * i], poses[3 * i + 1], poses[3 * i + 2]};
  }
  char extra;
  if (in.read(&extra, 1)) return Fail(error, "trailing bytes after the request");
  return true;
}

}  // namespace map_alignment
}  // namespace ceres
}  // namespace host_tools
}  // namespace rangeslam
