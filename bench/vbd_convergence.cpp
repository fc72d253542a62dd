// How many sweeps vertex block descent needs to reach the backward-Euler answer, and what a step
// costs: on the benchmark cloth (bench_scenes.h), hung for `--preroll` s by central difference
// so that it moves, one step of 10x and 100x the central-difference critical step is taken by
// the Newton oracle (src/tools/backward_euler.h, converged to 1e-10 N) and by vbd with
// 1, 2, 4, ... sweeps; each line gives the sweeps, vbd's largest node distance from the oracle,
// its residual, and the cost of its steps in ns per spring-step (one core, steps of a run of
// `--steps` steps from the same state). Writes a CSV (--out) and prints a table.
//
//   mss_vbd_convergence [--n 128] [--preroll 0.05] [--steps 50] [--out vbd.csv]
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>
#include <vector>

#include "backward_euler.h"
#include "bench_scenes.h"

namespace mss = mass_spring_sim;

namespace {

std::string scene(int n, int sweeps) {
  mss::bench::ClothSpec s;
  s.rows = n;
  s.cols = n;
  return "vbd_iterations: " + std::to_string(sweeps) + "\n" + mss::bench::cloth_yaml(s);
}

// The cloth after `preroll_s` of central difference at its automatic step, switched to vbd at h.
mss::World rolled(int n, int sweeps, double preroll_s, double h) {
  mss::World w = mss::bench::make_world(scene(n, sweeps));
  w.step_n(static_cast<int>(std::lround(preroll_s / w.time_step_s())));
  w.set_integrator(mss::IntegratorType::kVertexBlockDescent);
  if (!w.set_time_step(h)) std::abort();
  return w;
}

}  // namespace

int main(int argc, char** argv) {
  int n = 128, steps = 50;
  double preroll_s = 0.05;
  std::string out_path = "vbd_convergence.csv";
  for (int k = 1; k < argc; ++k) {
    const std::string a = argv[k];
    if (a == "--n" && k + 1 < argc) {
      n = std::atoi(argv[++k]);
    } else if (a == "--preroll" && k + 1 < argc) {
      preroll_s = std::atof(argv[++k]);
    } else if (a == "--steps" && k + 1 < argc) {
      steps = std::atoi(argv[++k]);
    } else if (a == "--out" && k + 1 < argc) {
      out_path = argv[++k];
    } else {
      std::fprintf(stderr, "usage: mss_vbd_convergence [--n N] [--preroll S] [--steps N] [--out F]\n");
      return 2;
    }
  }
  std::ofstream csv(out_path);
  csv << "n,dt_over_dt_cr,dt,sweeps,distance_m,residual_n,ns_per_spring_step,oracle_error_m\n";
  const double dt_cr = mss::bench::make_world(scene(n, 1)).critical_time_step_s();
  for (double factor : {10.0, 100.0}) {
    const double h = factor * dt_cr;
    mss::World base = rolled(n, 1, preroll_s, h);
    const auto oracle = mss::tools::backward_euler_step(base, h);
    const double springs = static_cast<double>(base.active_springs().size());
    std::printf("n = %d, h = %.3g s (%g x dt_cr): oracle %d Newton iterations, residual %.2g N, "
                "error < %.2g m\n", n, h, factor, oracle.newton_iterations, oracle.residual_n,
                oracle.last_correction_m);
    std::printf("%7s %12s %12s %14s\n", "sweeps", "distance m", "residual N", "ns/spring-step");
    for (int sweeps : {1, 2, 4, 8, 16, 32, 64, 128, 256}) {
      mss::World w = rolled(n, sweeps, preroll_s, h);
      if (!w.step()) std::abort();
      const double distance = (w.state().x - oracle.x).colwise().norm().maxCoeff();
      // The residual of vbd's answer, from the same start (base has not stepped).
      const double residual =
          mss::tools::backward_euler_residual(base, h, w.state().x).cwiseAbs().maxCoeff();
      const auto t0 = std::chrono::steady_clock::now();
      w.step_n(steps);
      const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      const double ns = s / (steps * springs) * 1e9;
      std::printf("%7d %12.3g %12.3g %14.1f\n", sweeps, distance, residual, ns);
      csv << n << "," << factor << "," << h << "," << sweeps << "," << distance << "," << residual
          << "," << ns << "," << oracle.last_correction_m << "\n";
    }
  }
  return 0;
}
