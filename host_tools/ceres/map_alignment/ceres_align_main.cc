// ceres_align: refines every alignment hypothesis of a request (see alignment_request.h) and prints
// one line per hypothesis plus the index of the cheapest. Used by `rangeslam eval`.

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "glog/logging.h"
#include "host_tools/ceres/map_alignment/alignment_request.h"
#include "host_tools/ceres/map_alignment/distance_field_2d.h"
#include "host_tools/ceres/map_alignment/map_aligner_2d.h"

namespace {

using rangeslam::host_tools::ceres::map_alignment::AlignmentRequest;
using rangeslam::host_tools::ceres::map_alignment::AlignmentResult2D;
using rangeslam::host_tools::ceres::map_alignment::DistanceField2D;
using rangeslam::host_tools::ceres::map_alignment::MapAligner2D;
using rangeslam::host_tools::ceres::map_alignment::MapAlignerOptions2D;
using rangeslam::host_tools::ceres::map_alignment::RobustLoss;

constexpr char kUsage[] =
    "usage: ceres_align [--request FILE|-] [--loss cauchy|huber] [--loss-scales 0.5,0.15]\n"
    "                   [--max-iterations N] [--search-cells N] [--search-step-m M]\n"
    "                   [--search-angle-step-deg D] [--search-angle-steps N] [--search-rounds N]\n"
    "                   [--search-points N] [--finalists N]\n"
    "Reads an alignment request (binary, see alignment_request.h; default stdin) and prints\n"
    "  hypothesis I X_M Y_M THETA_RAD INITIAL_COST FINAL_COST ITERATIONS SEARCH_IMPROVEMENTS\n"
    "per hypothesis, then `best I` (lowest final robust cost).\n"
    "example: ceres_align --request req.bin --loss cauchy --loss-scales 0.5,0.15\n";

[[noreturn]] void Usage(const std::string& message) {
  std::fprintf(stderr, "ceres_align: %s\n%s", message.c_str(), kUsage);
  std::exit(2);
}

double ParseDouble(const std::string& flag, const std::string& text) {
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || *end != '\0') Usage("bad number for " + flag + ": " + text);
  return v;
}

int ParseInt(const std::string& flag, const std::string& text, int min_value) {
  char* end = nullptr;
  const long v = std::strtol(text.c_str(), &end, 10);
  if (text.empty() || *end != '\0' || v < min_value || v > 1000000) {
    Usage("bad integer for " + flag + ": " + text);
  }
  return static_cast<int>(v);
}

}  // namespace

int main(int argc, char** argv) {
  google::InitGoogleLogging(argv[0]);
  FLAGS_logtostderr = true;
  FLAGS_minloglevel = google::GLOG_WARNING;

  MapAlignerOptions2D options;
  std::string request_path = "-";
  for (int i = 1; i < argc; ++i) {
    const std::string flag = argv[i];
    if (flag == "--help" || flag == "-h") {
      std::fputs(kUsage, stdout);
      return 0;
    }
    if (i + 1 >= argc) Usage("missing value for " + flag);
    const std::string value = argv[++i];
    if (flag == "--request") {
      request_path = value;
    } else if (flag == "--loss") {
      if (value == "cauchy") {
        options.loss = RobustLoss::kCauchy;
      } else if (value == "huber") {
        options.loss = RobustLoss::kHuber;
      } else {
        Usage("unknown loss " + value);
      }
    } else if (flag == "--loss-scales") {
      options.loss_scales_m.clear();
      std::stringstream list(value);
      std::string item;
      while (std::getline(list, item, ',')) {
        const double scale = ParseDouble(flag, item);
        if (!(scale > 0.0)) Usage("loss scales must be positive");
        options.loss_scales_m.push_back(scale);
      }
      if (options.loss_scales_m.empty()) Usage("empty --loss-scales");
    } else if (flag == "--max-iterations") {
      options.max_num_iterations = ParseInt(flag, value, 1);
    } else if (flag == "--search-cells") {
      options.search_radius_cells = ParseInt(flag, value, 0);
    } else if (flag == "--search-step-m") {
      options.search_step_m = ParseDouble(flag, value);
    } else if (flag == "--search-angle-step-deg") {
      options.search_angle_step_rad = ParseDouble(flag, value) * M_PI / 180.0;
    } else if (flag == "--search-angle-steps") {
      options.search_angle_steps = ParseInt(flag, value, 0);
    } else if (flag == "--search-rounds") {
      options.max_search_rounds = ParseInt(flag, value, 0);
    } else if (flag == "--search-points") {
      options.search_max_points = ParseInt(flag, value, 1);
    } else if (flag == "--finalists") {
      options.num_finalists = ParseInt(flag, value, 0);
    } else {
      Usage("unknown option " + flag);
    }
  }

  AlignmentRequest request;
  std::string error;
  bool ok;
  if (request_path == "-") {
    std::ios::sync_with_stdio(false);
    ok = rangeslam::host_tools::ceres::map_alignment::ReadAlignmentRequest(std::cin, &request, &error);
  } else {
    std::ifstream in(request_path, std::ios::binary);
    if (!in) {
      std::fprintf(stderr, "ceres_align: cannot open %s\n", request_path.c_str());
      return 1;
    }
    ok = rangeslam::host_tools::ceres::map_alignment::ReadAlignmentRequest(in, &request, &error);
  }
  if (!ok) {
    std::fprintf(stderr, "ceres_align: %s\n", error.c_str());
    return 1;
  }
  if (request.points_m.empty() || request.hypotheses.empty()) {
    std::fprintf(stderr, "ceres_align: the request has no points or no hypotheses\n");
    return 1;
  }

  DistanceField2D field(request.width, request.height, request.resolution_m, request.origin_x_m,
                        request.origin_y_m, std::move(request.field_m));
  MapAligner2D aligner(options, &field, request.points_m);
  const std::vector<AlignmentResult2D> results = aligner.AlignAll(request.hypotheses);
  size_t best = 0;
  double best_cost = 0.0;
  for (size_t i = 0; i < results.size(); ++i) {
    const AlignmentResult2D& r = results[i];
    std::printf("hypothesis %zu %.17g %.17g %.17g %.17g %.17g %d %d\n", i, r.refined.x_m, r.refined.y_m,
                r.refined.theta_rad, r.initial_cost, r.final_cost, r.iterations, r.search_improvements);
    if (i == 0 || r.final_cost < best_cost) {
      best = i;
      best_cost = r.final_cost;
    }
  }
  std::printf("best %zu\n", best);
  return 0;
}
