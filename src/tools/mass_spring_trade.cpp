// mass_spring_trade: the speed-accuracy trade study. Runs reference problems x integrators x
// time steps and writes one CSV row per run:
//   problem,integrator,time_step,dt_over_dt_cr,error,cpu_per_sim_second,steps,stable
// `error` is problem-specific and dimensionless (see each problem below); cpu_per_sim_second is
// wall seconds of stepping per simulated second on one core. scripts/trade_study.sh turns the CSV
// into work-precision diagrams and a summary (scripts/plot_trade.py).
//
//   mass_spring_trade [--out FILE.csv] [--quick] [--problem NAME]
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <iostream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "mass_spring_sim/core/scene.h"
#include "mass_spring_sim/core/world.h"

namespace mss = mass_spring_sim;

namespace {

const mss::IntegratorType kLadder[] = {
    mss::IntegratorType::kCentralDifference, mss::IntegratorType::kSymplecticEuler,
    mss::IntegratorType::kVelocityVerlet,    mss::IntegratorType::kRk4,
    mss::IntegratorType::kImplicitEuler,     mss::IntegratorType::kProjectiveDynamics};

// A run with fewer steps than this over its problem's duration is skipped.
constexpr long long kMinSteps = 16;

bool unconditionally_stable(mss::IntegratorType t) {
  return t == mss::IntegratorType::kImplicitEuler || t == mss::IntegratorType::kProjectiveDynamics;
}

// A reference problem: a scene, a duration, and an error measure of a run against the answer.
struct Problem {
  std::string name;
  std::string description;
  std::string yaml;
  double duration_s;
  // Called after every step; accumulates into *error (dimensionless).
  std::function<void(const mss::World&, double* error)> observe;
  // Called at the end (for errors judged on the final state only).
  std::function<void(const mss::World&, double* error)> finish;
  std::function<void(mss::Model&)> edit_model;  // optional initial-state edit
};

mss::World make_world(const Problem& p) {
  mss::Model model = mss::build_model(mss::parse_scene(p.yaml, p.name));
  if (p.edit_model) p.edit_model(model);
  return mss::World(std::move(model));
}

std::vector<Problem> problems(bool quick) {
  std::vector<Problem> out;
  const double scale = quick ? 0.25 : 1.0;  // --quick: shorter runs, for CI
  {  // 1. Damped oscillator, closed form: m y'' + (c m + d) y' + k y = 0.
    const double m = 0.5, k = 200.0, d = 0.5, c = 1.0, a0 = 0.05;
    const double w0 = std::sqrt(k / m), zeta = (c * m + d) / (2 * m * w0);
    const double wd = w0 * std::sqrt(1 - zeta * zeta);
    std::ostringstream y;
    y << "gravity: [0, 0, 0]\nenvironment_damping: " << c << "\nprojective_iterations: 20\n"
      << "bodies:\n  - {name: o, type: custom, nodes: [[0, 0, 0, 1], [" << 1 + a0 << ", 0, 0, " << m
      << "]], springs: [[0, 1, " << k << ", " << d << ", 1.0]], pinned: [0]}\n";
    Problem p{"oscillator", "one damped oscillator (closed form): max |y - y_exact| / y0 over 2 s",
              y.str(), 2.0, nullptr, nullptr, nullptr};
    p.observe = [=](const mss::World& w, double* e) {
      const double t = w.state().time_s;
      const double exact = a0 * std::exp(-zeta * w0 * t) *
                           (std::cos(wd * t) + zeta * w0 / wd * std::sin(wd * t));
      *e = std::max(*e, std::abs(w.state().x(0, 1) - 1.0 - exact) / a0);
    };
    p.duration_s *= scale;
    out.push_back(p);
  }
  {  // 2. Fixed-fixed chain, modes 1 and 3 superposed: exact modal solution.
    const int N = 10;
    const double m = 0.05, k = 100.0, h = 0.1, amp = 1e-3;
    // Captured by value: the observers outlive this scope.
    auto omega = [=](int n) { return 2 * std::sqrt(k / m) * std::sin(n * M_PI / (2.0 * (N + 1))); };
    auto shape = [=](int i, int n) { return std::sin(i * n * M_PI / (N + 1)); };
    std::ostringstream y;
    y << "gravity: [0, 0, 0]\nprojective_iterations: 20\nbodies:\n  - name: chain\n    type: custom\n    nodes: [";
    for (int i = 0; i <= N + 1; ++i) {
      y << (i ? ", " : "") << "[" << i * h + amp * (shape(i, 1) + 0.5 * shape(i, 3)) << ", 0, 0, " << m << "]";
    }
    y << "]\n    springs: [";
    for (int i = 0; i <= N; ++i) y << (i ? ", " : "") << "[" << i << ", " << i + 1 << ", " << k << ", 0, " << h << "]";
    y << "]\n    pinned: [0, " << N + 1 << "]\n";
    const double period = 2 * M_PI / omega(1);
    Problem p{"chain_modes", "fixed-fixed chain, modes 1 + 3 (exact modal solution): max |u - u_exact| / amplitude over 2 periods",
              y.str(), 2 * period, nullptr, nullptr, nullptr};
    p.observe = [=](const mss::World& w, double* e) {
      const double t = w.state().time_s;
      for (int i = 1; i <= N; ++i) {
        const double exact = amp * (shape(i, 1) * std::cos(omega(1) * t) +
                                    0.5 * shape(i, 3) * std::cos(omega(3) * t));
        *e = std::max(*e, std::abs(w.state().x(0, i) - i * h - exact) / amp);
      }
    };
    p.duration_s *= scale;
    out.push_back(p);
  }
  {  // 3. Hanging chain settling to rest: the static tip drop is exact, m g / k * N (N - 1) / 2.
    const int N = 10;
    const double m = 0.05, k = 50.0, g = 9.81, h = 0.1, c = 3.0;
    std::ostringstream y;
    y << "gravity: [0, 0, " << -g << "]\nenvironment_damping: " << c
      << "\nbodies:\n  - {name: chain, type: rope, nodes: " << N << ", start: [0, 0, 0], end: [0, 0, "
      << -(N - 1) * h << "], node_mass: " << m << ", stiffness: " << k << ", pinned: [0]}\n";
    const double drop = m * g / k * N * (N - 1) / 2.0;
    Problem p{"hanging_chain", "hanging chain released unstretched, c = 3/s: |tip drop - exact static drop| / drop after 4 s",
              y.str(), 4.0, nullptr, nullptr, nullptr};
    p.finish = [=](const mss::World& w, double* e) {
      *e = std::abs(-w.state().x(2, N - 1) - (N - 1) * h - drop) / drop;
    };
    p.duration_s *= scale;
    out.push_back(p);
  }
  {  // 4. Energy of an undamped, free, pre-stretched cloth.
    Problem p{"cloth_energy", "undamped free cloth 12x12, stretched 10 %: max |E - E0| / E0 over 1 s",
              "gravity: [0, 0, 0]\nbodies:\n  - {name: c, type: cloth, rows: 12, cols: 12, mass: 0.1,"
              " stiffness: 500, shear: {stiffness: 200}}\n",
              1.0, nullptr, nullptr, nullptr};
    p.edit_model = [](mss::Model& m) { m.initial_positions *= 1.1; };
    auto e0 = std::make_shared<double>(std::numeric_limits<double>::quiet_NaN());
    p.observe = [e0](const mss::World& w, double* e) {
      const double energy = w.diagnostics().total_energy_j();
      if (w.state().step == 1 || std::isnan(*e0)) *e0 = energy;
      *e = std::max(*e, std::abs(energy - *e0) / *e0);
    };
    p.duration_s *= scale;
    out.push_back(p);
  }
  // 5, 6: problems against a converged fine-step solution: RK4 (fourth order, damping at the
  // current velocity) at 1/32 of its critical step. (Central difference would not do: its lagged
  // spring damping is first order, so its fine solution carries an O(dt) error of its own.)
  auto against_reference = [scale](Problem p) {
    p.duration_s *= scale;
    auto ref = std::make_shared<Eigen::Matrix3Xd>();
    p.finish = [ref, p](const mss::World& w, double* e) {
      if (ref->size() == 0) {
        mss::World fine = make_world(p);
        fine.set_integrator(mss::IntegratorType::kRk4);
        fine.set_time_step(fine.critical_time_step_s() / 32);
        const int steps = static_cast<int>(std::ceil(p.duration_s / fine.time_step_s()));
        fine.step_n(steps);
        *ref = fine.state().x;
      }
      // Nodes' distance from the reference at the end, over the body's size (1 m).
      *e = (w.state().x - *ref).colwise().norm().maxCoeff();
    };
    return p;
  };
  out.push_back(against_reference(Problem{
      "cloth_sag", "cloth 16x16 hanging from two corners: max node distance to a converged solution at 1 s, per m of cloth",
      "environment_damping: 0.5\nprojective_iterations: 10\nbodies:\n  - {name: c, type: cloth, rows: 16, cols: 16, mass: 0.2,"
      " stiffness: 500, damping: 0.05, shear: {stiffness: 200, damping: 0.02}, pinned: [0, 15]}\n",
      1.0, nullptr, nullptr, nullptr}));
  out.push_back(against_reference(Problem{
      "stiff_cloth", "stiff cloth 12x12 (k = 5e6 N/m, 10^4 x the default): max node distance to a converged solution at 0.1 s",
      "environment_damping: 0.5\nprojective_iterations: 10\nbodies:\n  - {name: c, type: cloth, rows: 12, cols: 12, mass: 0.2,"
      " stiffness: 5.0e6, damping: 5, shear: {stiffness: 2.0e6}, pinned: [0, 11]}\n",
      0.1, nullptr, nullptr, nullptr}));
  return out;
}

std::vector<double> step_factors(mss::IntegratorType t, bool quick) {
  // Explicit methods: fractions of their own critical step. Implicit ones: multiples of the
  // central-difference critical step, where they earn their keep.
  if (unconditionally_stable(t)) {
    return quick ? std::vector<double>{10, 1} : std::vector<double>{30, 10, 3, 1, 0.3, 0.1};
  }
  return quick ? std::vector<double>{0.9, 0.3}
               : std::vector<double>{0.95, 0.5, 0.25, 0.125, 0.0625, 0.03125};
}

}  // namespace

int main(int argc, char** argv) {
  std::string out_path = "trade.csv", only;
  bool quick = false;
  for (int k = 1; k < argc; ++k) {
    const std::string a = argv[k];
    if (a == "--out" && k + 1 < argc) {
      out_path = argv[++k];
    } else if (a == "--quick") {
      quick = true;
    } else if (a == "--problem" && k + 1 < argc) {
      only = argv[++k];
    } else {
      std::cerr << "usage: mass_spring_trade [--out FILE.csv] [--quick] [--problem NAME]\n";
      return 2;
    }
  }
  std::ofstream csv(out_path);
  if (!csv) {
    std::cerr << "mass_spring_trade: cannot write '" << out_path << "'\n";
    return 2;
  }
  csv << "problem,integrator,time_step,dt_over_dt_cr,error,cpu_per_sim_second,steps,stable\n";
  std::vector<Problem> list = problems(quick);
  if (!only.empty()) {
    std::vector<Problem> kept;
    for (const Problem& p : list)
      if (p.name == only) kept.push_back(p);
    if (kept.empty()) {
      std::cerr << "mass_spring_trade: unknown problem '" << only << "'\n";
      return 2;
    }
    list = kept;
  }
  {  // One line per problem, name TAB description, for the plots and the summary.
    std::ofstream desc(out_path + ".descriptions");
    for (const Problem& p : list) desc << p.name << "\t" << p.description << "\n";
  }
  int total = 0, done = 0;
  for (const Problem& p : list) {
    (void)p;
    for (mss::IntegratorType t : kLadder) total += static_cast<int>(step_factors(t, quick).size());
  }
  const auto t_start = std::chrono::steady_clock::now();
  for (const Problem& p : list) {
    // The central-difference critical step of the scene: the unit of the implicit methods' steps.
    const double cd_dt_cr = make_world(p).critical_time_step_s();
    for (mss::IntegratorType t : kLadder) {
      for (double factor : step_factors(t, quick)) {
        mss::World w = make_world(p);
        w.set_integrator(t);
        const double unit = unconditionally_stable(t) ? cd_dt_cr : w.critical_time_step_s();
        const double dt = factor * unit;
        w.set_time_step(dt);
        const long long steps = static_cast<long long>(std::ceil(p.duration_s / dt - 1e-9));
        if (steps < kMinSteps) {  // too coarse to say anything about the motion
          ++done;
          continue;
        }
        double error = 0.0;
        bool stable = true;
        double stepping_s = 0.0;
        for (long long n = 0; n < steps; ++n) {
          const auto t0 = std::chrono::steady_clock::now();
          const bool ok = w.step();
          stepping_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
          if (!ok) {
            stable = false;
            break;
          }
          if (p.observe) p.observe(w, &error);
        }
        if (stable && !w.check_stability()) stable = false;  // short runs end with the check
        if (stable && p.finish) p.finish(w, &error);
        if (!stable || !std::isfinite(error)) error = std::numeric_limits<double>::infinity();
        const double sim_s = steps * dt;
        char line[512];
        std::snprintf(line, sizeof line, "%s,%s,%.6g,%.6g,%.6g,%.6g,%lld,%d\n", p.name.c_str(),
                      mss::integrator_name(t).c_str(), dt, dt / cd_dt_cr, error,
                      stepping_s / sim_s, steps, stable ? 1 : 0);
        csv << line << std::flush;
        ++done;
        const double elapsed =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
        std::fprintf(stderr, "[%3d/%3d %6.1f s] %-14s %-20s dt = %.3g s  error = %.3g%s\n", done,
                     total, elapsed, p.name.c_str(), mss::integrator_name(t).c_str(), dt, error,
                     stable ? "" : "  (unstable)");
      }
    }
  }
  std::fprintf(stderr, "mass_spring_trade: wrote %s (%d runs)\n", out_path.c_str(), done);
  return 0;
}
