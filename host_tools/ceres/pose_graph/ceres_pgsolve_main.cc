// ceres_pgsolve — the Ceres cross-check of rs_pgo (the core's rs_pgsolve): same input files (same reader), same
// residual, same loss, same options; prints the same "key: value" lines.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "host_tools/ceres/pose_graph/pose_graph_solver_2d.h"
#include "rangeslam/rs_pgsolve.h"
#include "rshost/posegraph_io.h"

namespace {

const char kUsage[] =
    "usage: ceres_pgsolve FILE [--format auto|g2o|toro] [--iterations N] [--huber S]\n"
    "                     [--robust loops|all] [--ftol X] [--gtol X] [--ptol X] [--repeat N]\n"
    "                     [--out FILE.g2o] [--verbose]\n"
    "\n"
    "Solves the pose graph in FILE with Ceres (Levenberg-Marquardt, SPARSE_NORMAL_CHOLESKY, one\n"
    "thread) from its vertices as initial guess, with the residual and Huber loss of rs_pgo,\n"
    "and prints the same figures as rs_pgo. The wall time is problem construction + Solve.\n"
    "Options as rs_pgo's (defaults: 100 iterations, tolerances 1e-12 / 1e-10 / 1e-12);\n"
    "--verbose adds Ceres's brief report.\n"
    "\n"
    "example:\n"
    "  ceres_pgsolve ../shared/data/posegraphs/csail.toro.graph --repeat 3\n";

int Die(const std::string& message) {
  std::fprintf(stderr, "ceres_pgsolve: %s\n", message.c_str());
  return 2;
}

bool ParsePositive(const char* s, double* out) {
  char* end = nullptr;
  const double v = std::strtod(s, &end);
  if (end == s || *end != '\0' || !std::isfinite(v) || v <= 0.0) return false;
  *out = v;
  return true;
}

bool ParseCount(const char* s, int* out) {
  char* end = nullptr;
  const long v = std::strtol(s, &end, 10);
  if (end == s || *end != '\0' || v <= 0 || v > 1000000000L) return false;
  *out = static_cast<int>(v);
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  namespace pg = ::rangeslam::host_tools::ceres::pose_graph;
  pg::PoseGraphOptions2D options;
  const char* path = nullptr;
  const char* out_path = nullptr;
  rs_posegraph_format_t format = RS_POSEGRAPH_AUTO;
  rs_posegraph_robust_t robust = RS_POSEGRAPH_ROBUST_LOOPS;
  int repeat = 1;
  bool verbose = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "-h" || a == "--help") {
      std::fputs(kUsage, stdout);
      return 0;
    }
    if (a == "--verbose") {
      verbose = true;
      continue;
    }
    if (a[0] != '-') {
      if (path != nullptr) return Die("more than one input file: " + a);
      path = argv[i];
      continue;
    }
    if (i + 1 >= argc) return Die("missing value after " + a);
    const char* v = argv[++i];
    bool ok = true;
    if (a == "--format") {
      ok = rs_posegraph_format_from_name(v, &format) == RS_OK;
    } else if (a == "--iterations") {
      ok = ParseCount(v, &options.max_num_iterations);
    } else if (a == "--repeat") {
      ok = ParseCount(v, &repeat);
    } else if (a == "--huber") {
      ok = ParsePositive(v, &options.huber_scale);
    } else if (a == "--ftol") {
      ok = ParsePositive(v, &options.function_tolerance);
    } else if (a == "--gtol") {
      ok = ParsePositive(v, &options.gradient_tolerance);
    } else if (a == "--ptol") {
      ok = ParsePositive(v, &options.parameter_tolerance);
    } else if (a == "--out") {
      out_path = v;
    } else if (a == "--robust") {
      const std::string w = v;
      ok = w == "loops" || w == "all";
      robust = w == "all" ? RS_POSEGRAPH_ROBUST_ALL : RS_POSEGRAPH_ROBUST_LOOPS;
    } else {
      std::fputs(kUsage, stderr);
      return Die("unknown option " + a);
    }
    if (!ok) return Die("bad value for " + a + ": " + v);
  }
  if (path == nullptr) {
    std::fputs(kUsage, stderr);
    return Die("no input file");
  }

  rs_posegraph_t graph;
  char err[512];
  if (rs_posegraph_read(path, format, &graph, err, sizeof(err)) != RS_OK) return Die(err);
  const uint32_t num_robust =
      options.huber_scale > 0.0 ? rs_posegraph_mark_robust(&graph, robust) : 0u;

  const pg::PoseGraphSolver2D solver(options);
  std::vector<double> times_ms;
  std::vector<rs_pose2_t> poses;
  pg::PoseGraphSummary2D summary;
  for (int r = 0; r < repeat; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    summary = solver.Solve(graph, &poses);
    const auto t1 = std::chrono::steady_clock::now();
    times_ms.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
  }
  std::sort(times_ms.begin(), times_ms.end());
  const size_t n = times_ms.size();
  const double median = n % 2 ? times_ms[n / 2] : 0.5 * (times_ms[n / 2 - 1] + times_ms[n / 2]);
  // The core's formula on Ceres's result: the two cost definitions must agree.
  const double core_formula_cost = rs_pgsolve_cost(
      poses.data(), graph.edges, graph.num_edges, options.huber_scale > 0.0 ? options.huber_scale : 1.0);

  std::printf("solver: ceres\n");
  std::printf("file: %s\n", path);
  std::printf("poses: %u\n", static_cast<unsigned>(graph.num_poses));
  std::printf("edges: %u\n", static_cast<unsigned>(graph.num_edges));
  std::printf("robust_edges: %u\n", static_cast<unsigned>(num_robust));
  std::printf("skipped_lines: %u\n", static_cast<unsigned>(graph.skipped_lines));
  std::printf("initial_cost: %.17g\n", summary.initial_cost);
  std::printf("final_cost: %.17g\n", summary.final_cost);
  std::printf("final_cost_core_formula: %.17g\n", core_formula_cost);
  std::printf("iterations: %d\n", summary.iterations);
  std::printf("successful_steps: %d\n", summary.successful_steps);
  std::printf("converged: %d\n", summary.converged ? 1 : 0);
  std::printf("repeat: %d\n", repeat);
  std::printf("time_ms_median: %.3f\n", median);
  if (verbose) std::printf("report: %s\n", summary.brief_report.c_str());

  int rc = 0;
  if (out_path != nullptr &&
      rs_posegraph_write_g2o(out_path, &graph, poses.data(), err, sizeof(err)) != RS_OK) {
    rc = Die(err);
  }
  rs_posegraph_free(&graph);
  return rc;
}
