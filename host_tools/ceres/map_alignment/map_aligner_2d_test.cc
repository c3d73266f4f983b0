#include "host_tools/ceres/map_alignment/map_aligner_2d.h"

#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include "gtest/gtest.h"
#include "host_tools/ceres/map_alignment/alignment_request.h"

namespace rangeslam {
namespace host_tools {
namespace ceres {
namespace map_alignment {
namespace {

struct Segment {
  Eigen::Vector2d a, b;
};

// An asymmetric floor plan: a 6 x 4 m room, an inner wall and a short stub.
std::vector<Segment> FloorPlan() {
  return {{{0, 0}, {6, 0}}, {{6, 0}, {6, 4}}, {{6, 4}, {0, 4}}, {{0, 4}, {0, 0}},
          {{2, 0}, {2, 2.5}}, {{4, 4}, {4, 3}}, {{4.5, 1}, {5.5, 1}}};
}

double DistanceToSegment(const Eigen::Vector2d& p, const Segment& s) {
  const Eigen::Vector2d d = s.b - s.a;
  const double t = std::clamp((p - s.a).dot(d) / d.squaredNorm(), 0.0, 1.0);
  return (s.a + t * d - p).norm();
}

constexpr double kResolution = 0.05;
constexpr double kOrigin = -1.0;
constexpr int kSize = 180;  // 9 m square

std::unique_ptr<DistanceField2D> MakeField() {
  std::vector<double> values(kSize * kSize);
  const std::vector<Segment> walls = FloorPlan();
  for (int r = 0; r < kSize; ++r) {
    for (int c = 0; c < kSize; ++c) {
      const Eigen::Vector2d p(kOrigin + c * kResolution, kOrigin + r * kResolution);
      double best = 1e9;
      for (const Segment& s : walls) best = std::min(best, DistanceToSegment(p, s));
      values[r * kSize + c] = best;
    }
  }
  return std::make_unique<DistanceField2D>(kSize, kSize, kResolution, kOrigin, kOrigin, std::move(values));
}

// Wall points expressed in a map frame that the pose `truth` maps onto the floor plan.
std::vector<Eigen::Vector2d> MapPoints(const Pose2D& truth) {
  std::vector<Eigen::Vector2d> points;
  const double c = std::cos(truth.theta_rad), s = std::sin(truth.theta_rad);
  for (const Segment& w : FloorPlan()) {
    const int n = static_cast<int>((w.b - w.a).norm() / 0.05);
    for (int i = 0; i <= n; ++i) {
      const Eigen::Vector2d g = w.a + (w.b - w.a) * (static_cast<double>(i) / n);
      const Eigen::Vector2d d(g.x() - truth.x_m, g.y() - truth.y_m);
      points.emplace_back(c * d.x() + s * d.y(), -s * d.x() + c * d.y());
    }
  }
  return points;
}

TEST(MapAligner2DTest, ConvergesFromCoarseHypothesis) {
  const auto field = MakeField();
  const Pose2D truth{1.3, -0.7, 0.4};
  MapAligner2D aligner(MapAlignerOptions2D(), field.get(), MapPoints(truth));
  const AlignmentResult2D r = aligner.Align(Pose2D{1.45, -0.55, 0.4 + 1.5 * M_PI / 180.0});
  EXPECT_NEAR(r.refined.x_m, truth.x_m, 0.005);
  EXPECT_NEAR(r.refined.y_m, truth.y_m, 0.005);
  EXPECT_NEAR(r.refined.theta_rad, truth.theta_rad, 0.1 * M_PI / 180.0);
  EXPECT_LT(r.final_cost, r.initial_cost);
  EXPECT_LT(r.final_cost, 1e-4);
}

TEST(MapAligner2DTest, WrongHypothesisCostsMore) {
  const auto field = MakeField();
  const Pose2D truth{0.2, 0.1, -1.0};
  MapAligner2D aligner(MapAlignerOptions2D(), field.get(), MapPoints(truth));
  const AlignmentResult2D good = aligner.Align(Pose2D{0.3, 0.0, -1.02});
  // Half a turn: the room outline fits, the inner walls do not.
  const AlignmentResult2D flipped = aligner.Align(Pose2D{0.2, 0.1, -1.0 + M_PI});
  EXPECT_GT(flipped.final_cost, 10.0 * good.final_cost);
  EXPECT_NEAR(good.refined.theta_rad, truth.theta_rad, 0.1 * M_PI / 180.0);
}

TEST(MapAligner2DTest, HuberLossAlsoConverges) {
  const auto field = MakeField();
  const Pose2D truth{-0.4, 0.6, 2.0};
  MapAlignerOptions2D options;
  options.loss = RobustLoss::kHuber;
  MapAligner2D aligner(options, field.get(), MapPoints(truth));
  const AlignmentResult2D r = aligner.Align(Pose2D{-0.3, 0.5, 2.01});
  EXPECT_NEAR(r.refined.x_m, truth.x_m, 0.005);
  EXPECT_NEAR(r.refined.y_m, truth.y_m, 0.005);
  EXPECT_NEAR(r.refined.theta_rad, truth.theta_rad, 0.1 * M_PI / 180.0);
}

TEST(MapAligner2DTest, AlignAllKeepsOrderAndSearchesOnlyFinalists) {
  const auto field = MakeField();
  const Pose2D truth{0.5, 0.2, 0.3};
  MapAlignerOptions2D options;
  options.num_finalists = 1;
  MapAligner2D aligner(options, field.get(), MapPoints(truth));
  // Two cells off in x: the neighbourhood search can fix what the solver alone might not.
  const std::vector<Pose2D> initial = {{0.5, 0.2, 0.3 + M_PI}, {0.6, 0.2, 0.31}};
  const std::vector<AlignmentResult2D> results = aligner.AlignAll(initial);
  ASSERT_EQ(results.size(), 2u);
  EXPECT_DOUBLE_EQ(results[0].initial.theta_rad, initial[0].theta_rad);
  EXPECT_DOUBLE_EQ(results[1].initial.x_m, initial[1].x_m);
  EXPECT_LT(results[1].final_cost, results[0].final_cost);
  EXPECT_EQ(results[0].search_improvements, 0);  // not a finalist
  EXPECT_NEAR(results[1].refined.x_m, truth.x_m, 0.005);
  EXPECT_NEAR(results[1].refined.theta_rad, truth.theta_rad, 0.1 * M_PI / 180.0);
  EXPECT_GE(results[0].refined.theta_rad, -M_PI);
  EXPECT_LT(results[0].refined.theta_rad, M_PI);
}

std::string RequestBytes(uint32_t version, uint32_t width, bool truncate) {
  std::string bytes = "RSAL";
  auto put = [&bytes](const void* p, size_t n) { bytes.append(static_cast<const char*>(p), n); };
  const uint32_t header[3] = {version, width, 4};
  put(header, sizeof(header));
  const double geometry[3] = {0.1, 0.0, 0.0};
  put(geometry, sizeof(geometry));
  const uint32_t counts[2] = {1, 1};
  put(counts, sizeof(counts));
  const std::vector<float> field(width * 4, 1.0f);
  put(field.data(), field.size() * sizeof(float));
  const double point[2] = {0.1, 0.2};
  put(point, sizeof(point));
  const double pose[3] = {0.0, 0.0, 0.0};
  put(pose, truncate ? sizeof(pose) - 1 : sizeof(pose));
  return bytes;
}

TEST(AlignmentRequestTest, ReadsWellFormedRequest) {
  std::istringstream in(RequestBytes(1, 5, false));
  AlignmentRequest request;
  std::string error;
  ASSERT_TRUE(ReadAlignmentRequest(in, &request, &error)) << error;
  EXPECT_EQ(request.width, 5);
  EXPECT_EQ(request.height, 4);
  ASSERT_EQ(request.points_m.size(), 1u);
  EXPECT_DOUBLE_EQ(request.points_m[0].y(), 0.2);
  EXPECT_EQ(request.hypotheses.size(), 1u);
}

TEST(AlignmentRequestTest, RefusesTruncatedWrongVersionAndTinyField) {
  AlignmentRequest request;
  std::string error;
  std::istringstream truncated(RequestBytes(1, 5, true));
  EXPECT_FALSE(ReadAlignmentRequest(truncated, &request, &error));
  EXPECT_EQ(error, "truncated hypotheses");
  std::istringstream version(RequestBytes(2, 5, false));
  EXPECT_FALSE(ReadAlignmentRequest(version, &request, &error));
  EXPECT_EQ(error, "unsupported alignment request version 2");
  std::istringstream tiny(RequestBytes(1, 2, false));
  EXPECT_FALSE(ReadAlignmentRequest(tiny, &request, &error));
  EXPECT_EQ(error, "distance field size out of range");
}

}  // namespace
}  // namespace map_alignment
}  // namespace ceres
}  // namespace host_tools
}  // namespace rangeslam
