// Peak resident memory of a 10^6-spring scene: a 500 x 500 cloth with edges and shear
// (997 002 springs). Prints VmHWM (peak RSS) and VmRSS from /proc/self/status after the build
// and after stepping, and the model's own array sizes for comparison.
//
//   mss_bench_memory [rows] [steps]
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

#include "bench_scenes.h"

namespace {

long status_kb(const std::string& key) {
  std::ifstream f("/proc/self/status");
  std::string line;
  while (std::getline(f, line)) {
    if (line.compare(0, key.size(), key) == 0) return std::atol(line.c_str() + key.size() + 1);
  }
  return -1;
}

void report(const char* when) {
  std::printf("%-22s peak RSS (VmHWM) %7.1f MB, RSS %7.1f MB\n", when,
              status_kb("VmHWM") / 1024.0, status_kb("VmRSS") / 1024.0);
}

}  // namespace

int main(int argc, char** argv) {
  const int rows = argc > 1 ? std::atoi(argv[1]) : 500;
  const int steps = argc > 2 ? std::atoi(argv[2]) : 100;
  report("start");
  mass_spring_sim::bench::ClothSpec spec;
  spec.rows = spec.cols = rows;
  const std::string yaml = mass_spring_sim::bench::cloth_yaml(spec);
  mass_spring_sim::World w = mass_spring_sim::bench::make_world(yaml);
  std::printf("cloth %dx%d: %d nodes, %d springs\n", rows, rows, w.model().node_count(),
              w.model().spring_count());
  report("after build");
  for (int k = 0; k < steps; ++k) w.step();
  report("after steps");
  // What the general path's arrays take, for comparison (not a bound: the grid fast path,
  // which this cloth takes, allocates no per-spring forces, 24 MB here, and has arrays of its
  // own, GridKernel::bytes()). Per spring: the model's i, j (int), k, d, l0, tear
  // length (double) and family (byte); the active copy's i, j, k, d, l0 and model index; the
  // per-spring force of the gather (3 doubles); two incidence entries (int); alive flags in the
  // state and the snapshot. Per node: x, x_prev, v, target (3 doubles each) in the state and the
  // snapshot, initial x and v, force, mass, inverse mass, incidence offset, flags.
  const double s = w.model().spring_count(), n = w.model().node_count();
  const double per_spring = (2 * 4 + 4 * 8 + 1) + (2 * 4 + 3 * 8 + 4) + 3 * 8 + 2 * 4 + 2;
  const double per_node = 2 * 4 * 24 + 2 * 24 + 24 + 2 * 8 + 4 + 4 + 8;
  std::printf(
      "general path arrays: about %.1f MB (springs %.1f MB at %.0f B each, nodes %.1f MB at %.0f B "
      "each)\n",
      (s * per_spring + n * per_node) / 1048576.0, s * per_spring / 1048576.0, per_spring,
      n * per_node / 1048576.0, per_node);
  return 0;
}
