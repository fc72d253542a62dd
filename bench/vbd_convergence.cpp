// How many sweeps vertex block descent needs to reach the backward-Euler answer, and what a step
// costs: on the benchmark cloth (bench_scenes.h), hung for `--preroll` s by central difference
// so that it moves, one step of 10x and 100x the central-difference critical step is taken by
// the Newton oracle (src/tools/backward_euler.h, converged to 1e-10 N) and by vbd with
// 1, 2, 4, ... sweeps; each line gives the sweeps, vbd's largest node distance from the oracle,
// its residual, and the cost of its steps in ns per spring-step (one core, steps of a run of
// `--steps` steps from the same state). Writes a CSV (--out) and prints a table.
// Then the swing: the cloth released flat for `--swing` s, its centre of mass's height z(t)
// against central difference at its automatic step (the reference): the largest |z - z_ref|
// and the time of the first lowest point, for vbd at 10x and 100x and, with --implicit, implicit
// Euler at 100x (`--swing 0` leaves the swing out; `--steps 0` the one-step table).
// With --period S, --small_period S and --drape S, what a user of a large step looks at, for vbd
// and bdf2 at several steps and iteration counts: the swing period and amplitude of the cloth
// released flat and of its first mode pushed from the hanging drape (the periods between
// crossings of the centre of mass's y, against central difference, whose own error is stated),
// and the distance of the settled drape from the nearest static equilibrium (--drape_large: at
// 100x only).
//
//   mss_vbd_convergence [--n 128] [--preroll 0.05] [--steps 50] [--swing 1.0] [--implicit]
//                       [--swing_sweeps 0,1,4,16,64] [--no_plain] [--period S]
//                       [--small_period S] [--drape S] [--drape_large] [--out vbd.csv]
#include <algorithm>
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

std::string scene(int n, int sweeps, bool multigrid = true) {
  mss::bench::ClothSpec s;
  s.rows = n;
  s.cols = n;
  return "vbd_iterations: " + std::to_string(sweeps) + "\nvbd_multigrid: " +
         (multigrid ? "true" : "false") + "\n" + mss::bench::cloth_yaml(s);
}

// The cloth after `preroll_s` of central difference at its automatic step, switched to vbd at h.
mss::World rolled(int n, int sweeps, bool multigrid, double preroll_s, double h) {
  mss::World w = mss::bench::make_world(scene(n, sweeps, multigrid));
  w.step_n(static_cast<int>(std::lround(preroll_s / w.time_step_s())));
  w.set_integrator(mss::IntegratorType::kVertexBlockDescent);
  if (!w.set_time_step(h)) std::abort();
  return w;
}

// The swing period and its amplitude: the cloth released flat swings about its pinned edge
// (y = 0); the centre of mass's y crosses 0 twice a period. Crossing times are interpolated
// linearly between steps (at a crossing y'' ~ 0, so the error is third order in the step).
struct Swing2 {
  std::vector<double> crossings;   // times of y_c = 0 [s]
  std::vector<double> amplitudes;  // largest |y_c| between successive crossings [m]
  double wall_s = 0.0;
  bool stable = true;
};

// From `start` (null: released flat), crossings of y_c = y0.
Swing2 swing_run(int n, mss::IntegratorType type, double h, int iterations, double seconds,
                 const mss::WorldState* start = nullptr, double y0 = 0.0) {
  mss::World w = mss::bench::make_world(scene(n, iterations));
  if (start != nullptr && !w.set_state(*start)) std::abort();
  if (type != mss::IntegratorType::kCentralDifference || h > 0.0) {
    w.set_integrator(type);
    if (!w.set_time_step(h)) std::abort();
  }
  Swing2 s;
  double y_last = w.body_center_of_mass(0).y() - y0, t_last = w.state().time_s, peak = 0.0;
  const int count = static_cast<int>(std::lround(seconds / w.time_step_s()));
  const auto t0 = std::chrono::steady_clock::now();
  for (int k = 0; k < count; ++k) {
    if (!w.step()) {
      s.stable = false;
      break;
    }
    const double y = w.body_center_of_mass(0).y() - y0, t = w.state().time_s;
    peak = std::max(peak, std::abs(y));
    if ((y < 0.0) != (y_last < 0.0)) {
      s.crossings.push_back(t_last + (t - t_last) * y_last / (y_last - y));
      if (s.crossings.size() > 1) s.amplitudes.push_back(peak);
      peak = 0.0;
    }
    y_last = y;
    t_last = t;
  }
  s.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return s;
}

// small: from the hanging drape (5 s with c = 3/s), every free node pushed at 0.1 m/s along y
// and c = 0: the first swing mode at a small amplitude. Otherwise released flat (a swing of 90
// degrees that folds the cloth).
void period_study(int n, double seconds, bool implicit, bool small, std::ofstream& csv) {
  const double dt_cr = mss::bench::make_world(scene(n, 1)).critical_time_step_s();
  const auto cd = mss::IntegratorType::kCentralDifference;
  mss::WorldState pushed;
  double y0 = 0.0;
  if (small) {
    mss::World w = mss::bench::make_world(scene(n, 1));
    if (!w.set_environment_damping(3.0)) std::abort();
    w.step_n(static_cast<int>(std::lround(5.0 / w.time_step_s())));
    y0 = w.body_center_of_mass(0).y();
    if (!w.set_environment_damping(0.0)) std::abort();
    pushed = w.world_state();
    for (int i = 0; i < pushed.state.v.cols(); ++i)
      if (!pushed.state.pinned[i]) pushed.state.v(1, i) += 0.1;
    pushed.state.x_prev = pushed.state.x - w.time_step_s() * pushed.state.v;
  }
  const mss::WorldState* start = small ? &pushed : nullptr;
  const Swing2 ref = swing_run(n, cd, 0.0, 1, seconds, start, y0);
  const Swing2 half = swing_run(n, cd, 0.45 * dt_cr, 1, seconds, start, y0);
  auto period = [](const Swing2& s, std::size_t k) {  // the k-th full period
    return k + 2 < s.crossings.size() ? s.crossings[k + 2] - s.crossings[k] : NAN;
  };
  auto amp = [](const Swing2& x, std::size_t k) {
    return k < x.amplitudes.size() ? x.amplitudes[k] : NAN;
  };
  std::printf("\nswing period, %s, %g s: central difference at 0.9 dt_cr (the reference) and "
              "at 0.45 dt_cr (its error)\n",
              small ? "pushed at 0.1 m/s from the hanging drape" : "released flat", seconds);
  std::printf("reference periods %.5f s, %.5f s (error %.1e, %.1e s); amplitudes %.4f, %.4f m "
              "(error %.1e, %.1e m)\n", period(ref, 0), period(ref, 1),
              std::abs(period(ref, 0) - period(half, 0)),
              std::abs(period(ref, 1) - period(half, 1)), amp(ref, 1), amp(ref, 3),
              std::abs(amp(ref, 1) - amp(half, 1)), std::abs(amp(ref, 3) - amp(half, 3)));
  std::printf("%-16s %8s %10s %12s %12s %14s %14s %12s\n", "method", "dt/dt_cr", "iterations",
              "period 1 %", "period 2 %", "amplitude 1 %", "amplitude 2 %", "sim s/wall s");
  csv << "\n" << (small ? "small_" : "")
      << "period,method,dt_over_dt_cr,iterations,period1_s,period2_s,period1_ref_s,"
         "period2_ref_s,amplitude1_m,amplitude2_m,amplitude1_ref_m,amplitude2_ref_m,"
         "sim_s_per_wall_s\n";
  struct Config {
    mss::IntegratorType type;
    double factor;
    int iterations;
  };
  const auto vbd = mss::IntegratorType::kVertexBlockDescent;
  const auto bdf2 = mss::IntegratorType::kBdf2;
  std::vector<Config> configs = {{vbd, 10, 3},   {vbd, 30, 3},   {vbd, 100, 2},
                                 {vbd, 100, 3},  {vbd, 100, 4},  {vbd, 100, 30},
                                 {bdf2, 30, 3},  {bdf2, 100, 2}, {bdf2, 100, 3},
                                 {bdf2, 100, 4}, {bdf2, 100, 30}};
  if (implicit) configs.push_back({mss::IntegratorType::kImplicitEuler, 100, 1});
  for (const Config& c : configs) {
    const Swing2 s = swing_run(n, c.type, c.factor * dt_cr, c.iterations, seconds, start, y0);
    auto rel = [](double a, double b) { return 100.0 * (a - b) / b; };
    // Amplitudes 1 and 3 are the swings after the first and second full period.
    std::printf("%-16s %8g %10d %12.2f %12.2f %14.2f %14.2f %12.3f%s\n",
                mss::integrator_name(c.type).c_str(), c.factor, c.iterations,
                rel(period(s, 0), period(ref, 0)), rel(period(s, 1), period(ref, 1)),
                rel(amp(s, 1), amp(ref, 1)), rel(amp(s, 3), amp(ref, 3)),
                seconds / s.wall_s, s.stable ? "" : "  (rolled back)");
    csv << (small ? "small_" : "") << "period," << mss::integrator_name(c.type) << ","
        << c.factor << "," << c.iterations
        << "," << period(s, 0) << "," << period(s, 1) << "," << period(ref, 0) << ","
        << period(ref, 1) << "," << amp(s, 1) << "," << amp(s, 3) << "," << amp(ref, 1) << ","
        << amp(ref, 3) << "," << seconds / s.wall_s << "\n";
  }
}

// The settled drape: with C = cM (c = 3 / s) the cloth comes to rest; what a method settles to
// must be the static equilibrium. The cloth released flat folds as it falls, and where it comes
// to rest can differ between methods (the springs have many equilibria), so each run is judged
// against the equilibrium nearest to where it settled, reached from
// there: backward-Euler steps by the Newton oracle, each converged to 1e-10 N, until they stop.
void drape_study(int n, double seconds, bool large_only, std::ofstream& csv) {
  const double dt_cr = mss::bench::make_world(scene(n, 1)).critical_time_step_s();
  std::printf("\nsettled drape after %g s with c = 3/s: distance to the nearest static "
              "equilibrium (Newton oracle)\n", seconds);
  std::printf("%-20s %8s %10s %12s %12s %16s %12s %12s\n", "method", "dt/dt_cr", "iterations",
              "speed m/s", "residual N", "max distance m", "oracle err", "oracle res N");
  csv << "\ndrape,method,dt_over_dt_cr,iterations,speed_m_per_s,static_residual_n,"
         "max_distance_m,oracle_error_m\n";
  const auto vbd = mss::IntegratorType::kVertexBlockDescent;
  const auto cd = mss::IntegratorType::kCentralDifference;
  struct Config {
    mss::IntegratorType type;
    double factor;
    int iterations;
  };
  for (const Config& c : {Config{cd, 0.9, 1}, Config{vbd, 10, 3}, Config{vbd, 100, 2},
                          Config{vbd, 100, 3}}) {
    if (large_only && c.factor < 100) continue;
    mss::World w = mss::bench::make_world(scene(n, c.iterations));
    if (!w.set_environment_damping(3.0)) std::abort();
    if (c.type != cd) {
      w.set_integrator(c.type);
      if (!w.set_time_step(c.factor * dt_cr)) std::abort();
    }
    w.step_n(static_cast<int>(std::lround(seconds / w.time_step_s())));
    // Backward-Euler steps of 50 ms by the Newton oracle from where the run settled, until a
    // step moves no node by more than 1e-9 m: the equilibrium nearest to it.
    const mss::Matrix3Xd at_rest = w.state().x;
    // Where it settled: its largest node speed, and the largest static residual there (the
    // backward-Euler residual of a 100 s step from rest, inertia 1e-9 of the springs').
    const double speed = w.state().v.colwise().norm().maxCoeff();
    mss::WorldState still = w.world_state();
    still.state.v.setZero();
    still.state.x_prev = still.state.x;
    mss::World& at = w;
    if (!at.set_state(still)) std::abort();
    const double static_residual =
        mss::tools::backward_euler_residual(at, 100.0, at_rest).cwiseAbs().maxCoeff();
    mss::World& settled = w;
    settled.set_integrator(mss::IntegratorType::kImplicitEuler);
    if (!settled.set_time_step(0.05)) std::abort();
    mss::tools::BackwardEulerStep eq;
    for (int k = 0; k < 400; ++k) {
      eq = mss::tools::backward_euler_step(settled, 0.05);
      if (!eq.converged) break;
      const double moved = (eq.x - settled.state().x).colwise().norm().maxCoeff();
      mss::WorldState st = settled.world_state();
      st.state.x = eq.x;
      st.state.x_prev = eq.x;
      st.state.v.setZero();
      if (!settled.set_state(st)) std::abort();
      if (moved < 1e-9) break;
    }
    const double d = (at_rest - eq.x).colwise().norm().maxCoeff();
    const std::string name = mss::integrator_name(c.type);
    std::printf("%-20s %8g %10d %12.2g %12.2g %16.3g %12.2g %12.2g%s\n", name.c_str(), c.factor,
                c.iterations, speed, static_residual, d, eq.last_correction_m, eq.residual_n,
                eq.converged ? "" : "  (oracle did not converge)");
    csv << "drape," << name << "," << c.factor << "," << c.iterations << "," << speed << ","
        << static_residual << "," << d << "," << eq.last_correction_m << "\n";
  }
}

}  // namespace

int main(int argc, char** argv) {
  int n = 128, steps = 50;
  double preroll_s = 0.05, swing_s = 1.0;
  bool implicit = false, plain = true;
  double period_s = 0.0, small_period_s = 0.0, drape_s = 0.0;
  bool drape_large = false;
  std::vector<int> swing_sweeps{0, 1, 4, 16, 64};
  std::string out_path = "vbd_convergence.csv";
  for (int k = 1; k < argc; ++k) {
    const std::string a = argv[k];
    if (a == "--n" && k + 1 < argc) {
      n = std::atoi(argv[++k]);
    } else if (a == "--preroll" && k + 1 < argc) {
      preroll_s = std::atof(argv[++k]);
    } else if (a == "--period" && k + 1 < argc) {
      period_s = std::atof(argv[++k]);
    } else if (a == "--small_period" && k + 1 < argc) {
      small_period_s = std::atof(argv[++k]);
    } else if (a == "--drape" && k + 1 < argc) {
      drape_s = std::atof(argv[++k]);
    } else if (a == "--drape_large") {
      drape_large = true;
    } else if (a == "--no_plain") {
      plain = false;
    } else if (a == "--implicit") {
      implicit = true;
    } else if (a == "--swing" && k + 1 < argc) {
      swing_s = std::atof(argv[++k]);
    } else if (a == "--steps" && k + 1 < argc) {
      steps = std::atoi(argv[++k]);
    } else if (a == "--swing_sweeps" && k + 1 < argc) {
      swing_sweeps.clear();
      for (const char* c = argv[++k]; *c != 0;) {
        char* end = nullptr;
        swing_sweeps.push_back(static_cast<int>(std::strtol(c, &end, 10)));
        c = *end == ',' ? end + 1 : end;
        if (end == c && *c != 0) break;
      }
    } else if (a == "--out" && k + 1 < argc) {
      out_path = argv[++k];
    } else {
      std::fprintf(stderr, "usage: mss_vbd_convergence [--n N] [--preroll S] [--steps N] "
                           "[--swing S] [--swing_sweeps 1,4] [--no_plain] [--implicit] "
                           "[--period S] [--small_period S] [--drape S] [--drape_large] "
                           "[--out F]\n");
      return 2;
    }
  }
  std::setvbuf(stdout, nullptr, _IOLBF, 0);  // progress, line by line
  std::ofstream csv(out_path);
  csv << "n,dt_over_dt_cr,dt,sweeps,multigrid,distance_m,residual_n,ns_per_spring_step,"
         "oracle_error_m\n";
  const double dt_cr = mss::bench::make_world(scene(n, 1)).critical_time_step_s();
  for (double factor : {10.0, 100.0}) {
    if (steps <= 0) break;  // the swing only
    const double h = factor * dt_cr;
    mss::World base = rolled(n, 1, false, preroll_s, h);
    const auto oracle = mss::tools::backward_euler_step(base, h);
    const double springs = static_cast<double>(base.active_springs().size());
    std::printf("n = %d, h = %.3g s (%g x dt_cr): oracle %d Newton iterations, residual %.2g N, "
                "error < %.2g m\n", n, h, factor, oracle.newton_iterations, oracle.residual_n,
                oracle.last_correction_m);
    std::printf("%7s %9s %12s %12s %14s\n", "sweeps", "multigrid", "distance m", "residual N",
                "ns/spring-step");
    for (int sweeps : {1, 2, 4, 8, 16, 32, 64, 128, 256})
    for (bool multigrid : {false, true}) {
      if (sweeps > 16 && steps > 5) continue;  // long: the cost per sweep is known by then
      mss::World w = rolled(n, sweeps, multigrid, preroll_s, h);
      if (!w.step()) std::abort();
      const double distance = (w.state().x - oracle.x).colwise().norm().maxCoeff();
      // The residual of vbd's answer, from the same start (base has not stepped).
      const double residual =
          mss::tools::backward_euler_residual(base, h, w.state().x).cwiseAbs().maxCoeff();
      const auto t0 = std::chrono::steady_clock::now();
      w.step_n(steps);
      const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      const double ns = s / (steps * springs) * 1e9;
      std::printf("%7d %9s %12.3g %12.3g %14.1f\n", sweeps, multigrid ? "yes" : "no", distance,
                  residual, ns);
      csv << n << "," << factor << "," << h << "," << sweeps << "," << multigrid << ","
          << distance << "," << residual << "," << ns << "," << oracle.last_correction_m << "\n";
    }
  }
  if (period_s > 0.0) period_study(n, period_s, implicit, false, csv);
  if (small_period_s > 0.0) period_study(n, small_period_s, implicit, true, csv);
  if (drape_s > 0.0) drape_study(n, drape_s, drape_large, csv);
  if (swing_s <= 0.0) return 0;
  // The swing. A run's z(t) is sampled at its own steps; the reference's, every 1 ms, is
  // interpolated linearly between its steps (dt_cr / 0.9 apart: far below what is judged).
  struct Swing {
    std::vector<double> t, z;
    double unstable_at_s = -1.0;  // when World's blow-up monitor rolled the run back, or -1
    std::string reason;
  };
  auto run = [&](mss::IntegratorType type, double h, int sweeps, bool multigrid) {
    mss::World w = mss::bench::make_world(scene(n, sweeps, multigrid));
    if (type != mss::IntegratorType::kCentralDifference) {
      w.set_integrator(type);
      if (!w.set_time_step(h)) std::abort();
    }
    Swing s{{0.0}, {w.body_center_of_mass(0).z()}, -1.0, ""};
    const int count = static_cast<int>(std::lround(swing_s / w.time_step_s()));
    for (int k = 0; k < count; ++k) {
      if (!w.step()) {
        s.unstable_at_s = w.instability().time_s;
        s.reason = w.instability().reason.substr(0, w.instability().reason.find(" with"));
        break;
      }
      s.t.push_back(w.state().time_s);
      s.z.push_back(w.body_center_of_mass(0).z());
    }
    return s;
  };
  auto lowest = [](const Swing& s) {
    std::size_t k = 0;
    while (k + 1 < s.z.size() && s.z[k + 1] <= s.z[k]) ++k;
    return s.t[k];
  };
  const Swing ref = run(mss::IntegratorType::kCentralDifference, 0.0, 1, false);
  auto z_ref = [&](double t) {
    const auto it = std::lower_bound(ref.t.begin(), ref.t.end(), t);
    if (it == ref.t.begin()) return ref.z.front();
    if (it == ref.t.end()) return ref.z.back();
    const std::size_t k = it - ref.t.begin();
    const double a = (t - ref.t[k - 1]) / (ref.t[k] - ref.t[k - 1]);
    return ref.z[k - 1] + a * (ref.z[k] - ref.z[k - 1]);
  };
  std::printf("\nswing from flat, %g s: central difference at its automatic step, lowest point at "
              "%.4f s\n", swing_s, lowest(ref));
  std::printf("%-16s %8s %7s %9s %16s %16s  %s\n", "method", "dt/dt_cr", "sweeps", "multigrid",
              "max |z - z_ref| m", "lowest point s", "blow-up (rolled back; the run stops there)");
  csv << "\nswing,method,dt_over_dt_cr,sweeps,multigrid,max_dz_m,lowest_s,lowest_ref_s,"
         "unstable_at_s\n";
  for (double factor : {10.0, 100.0})
  for (bool multigrid : {false, true}) {
    for (int sweeps : swing_sweeps) {  // 0: implicit Euler
      if ((sweeps == 0 && multigrid) || (sweeps > 0 && !multigrid && !plain)) continue;
      // Implicit Euler, and 16 sweeps and more at 10x, take minutes on the 128^2 cloth; the
      // implicit Euler column is in docs/trade_study.md from a run with --implicit.
      if ((sweeps == 0 && !implicit) || (factor == 10.0 && sweeps >= 16)) continue;
      const mss::IntegratorType type = sweeps == 0 ? mss::IntegratorType::kImplicitEuler
                                                   : mss::IntegratorType::kVertexBlockDescent;
      const Swing s = run(type, factor * dt_cr, std::max(1, sweeps), multigrid);
      double dz = 0.0;
      for (std::size_t k = 0; k < s.t.size(); ++k)
        dz = std::max(dz, std::abs(s.z[k] - z_ref(s.t[k])));
      const std::string name = mss::integrator_name(type);
      const std::string blown =
          s.unstable_at_s < 0 ? "" : "at " + std::to_string(s.unstable_at_s) + " s: " + s.reason;
      std::printf("%-16s %8g %7d %9s %16.3g %16.4f  %s\n", name.c_str(), factor, sweeps,
                  multigrid ? "yes" : "no", dz, lowest(s), blown.c_str());
      csv << "swing," << name << "," << factor << "," << sweeps << "," << multigrid << "," << dz
          << "," << lowest(s)
          << "," << lowest(ref) << "," << s.unstable_at_s << "\n";
    }
  }
  return 0;
}
