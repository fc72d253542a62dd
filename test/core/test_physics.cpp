// The integrator against answers known exactly for the discrete model: a damped oscillator, a
// fixed-fixed chain's eigenfrequencies, a hanging chain's static drop, a free cube's ballistic
// path and momentum, a free cloth's energy.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <sstream>

#include "test_util.h"

namespace mass_spring_sim {
namespace {

using test::model_from_yaml;

// One mass m on a spring k to a pinned anchor, displaced by `a0` from rest, environmental
// damping c, no gravity: m y'' + c m y' + k y = 0.
std::string oscillator_yaml(double m, double k, double d, double c, double a0) {
  std::ostringstream s;
  s << "gravity: [0, 0, 0]\nenvironment_damping: " << c << "\nbodies:\n"
    << "  - name: osc\n    type: custom\n    nodes: [[0, 0, 0, 1.0], [" << 1.0 + a0 << ", 0, 0, "
    << m << "]]\n    springs: [[0, 1, " << k << ", " << d << ", 1.0]]\n    pinned: [0]\n";
  return s.str();
}

// Closed form of y'' + 2 zeta w0 y' + w0^2 y = 0, y(0) = a0, y'(0) = 0 (underdamped).
double oscillator_exact(double w0, double zeta, double a0, double t) {
  const double wd = w0 * std::sqrt(1.0 - zeta * zeta);
  return a0 * std::exp(-zeta * w0 * t) * (std::cos(wd * t) + zeta * w0 / wd * std::sin(wd * t));
}

// Largest |y - y_exact| over [0, T] at step dt.
double oscillator_error(double c, double d, double dt, double duration) {
  const double m = 0.5, k = 200.0, a0 = 0.05;
  World w(model_from_yaml(oscillator_yaml(m, k, d, c, a0)));
  EXPECT_TRUE(w.set_time_step(dt));
  const double w0 = std::sqrt(k / m);
  const double zeta = (c * m + d) / (2.0 * m * w0);
  double err = 0.0;
  const int steps = static_cast<int>(std::lround(duration / dt));
  for (int n = 0; n < steps; ++n) {
    EXPECT_TRUE(w.step());
    const double y = w.state().x(0, 1) - 1.0;
    err = std::max(err, std::abs(y - oscillator_exact(w0, zeta, a0, w.state().time_s)));
  }
  return err;
}

TEST(Oscillator, EnvironmentalDampingConvergesAsDtSquared) {
  // c = 2/s, zeta = 0.05. Error ratio for halved steps must approach 4 (second order).
  const double e1 = oscillator_error(2.0, 0.0, 2e-3, 1.0);
  const double e2 = oscillator_error(2.0, 0.0, 1e-3, 1.0);
  const double e3 = oscillator_error(2.0, 0.0, 5e-4, 1.0);
  EXPECT_LT(e1, 1e-3 * 0.05 * 20);
  EXPECT_NEAR(e1 / e2, 4.0, 0.3);
  EXPECT_NEAR(e2 / e3, 4.0, 0.3);
}

TEST(Oscillator, UndampedConvergesAsDtSquared) {
  const double e1 = oscillator_error(0.0, 0.0, 2e-3, 1.0);
  const double e2 = oscillator_error(0.0, 0.0, 1e-3, 1.0);
  EXPECT_NEAR(e1 / e2, 4.0, 0.3);
}

TEST(Oscillator, LaggedSpringDampingIsFirstOrder) {
  // The documented choice (central_difference.h): the damping velocity of Eq. 2 is lagged,
  // (u_t - u_{t-dt}) / dt, so spring damping converges at first order.
  const double e1 = oscillator_error(0.0, 1.0, 2e-3, 1.0);
  const double e2 = oscillator_error(0.0, 1.0, 1e-3, 1.0);
  EXPECT_NEAR(e1 / e2, 2.0, 0.3);
  EXPECT_LT(e2, 0.05 * 0.02);
}

// Zero crossings of y(t) with linear interpolation -> mean period.
double measured_omega(World& w, int node_global, double rest_x, int steps) {
  double last_y = w.state().x(0, node_global) - rest_x;
  double last_t = w.state().time_s;
  std::vector<double> crossings;
  for (int n = 0; n < steps; ++n) {
    EXPECT_TRUE(w.step());
    const double y = w.state().x(0, node_global) - rest_x;
    const double t = w.state().time_s;
    if ((last_y < 0.0) != (y < 0.0))
      crossings.push_back(last_t + (t - last_t) * last_y / (last_y - y));
    last_y = y;
    last_t = t;
  }
  EXPECT_GE(crossings.size(), 4u);
  const double half_period = (crossings.back() - crossings.front()) / (crossings.size() - 1);
  return M_PI / half_period;
}

TEST(FixedFixedChain, EigenfrequenciesMatchTheDiscreteFormula) {
  // N free masses between two pinned ends: w_n = 2 sqrt(k/m) sin(n pi / (2 (N + 1))).
  const int N = 10;
  const double m = 0.1, k = 250.0, spacing = 0.1;
  for (int mode : {1, 3}) {
    std::ostringstream s;
    s << "gravity: [0, 0, 0]\nbodies:\n  - name: chain\n    type: custom\n    nodes: [";
    for (int i = 0; i <= N + 1; ++i) {
      // Mode shape as initial axial displacement.
      const double u = 1e-3 * std::sin(i * mode * M_PI / (N + 1));
      s << (i ? ", " : "") << "[" << i * spacing + u << ", 0, 0, " << m << "]";
    }
    s << "]\n    springs: [";
    for (int i = 0; i <= N; ++i)
      s << (i ? ", " : "") << "[" << i << ", " << i + 1 << ", " << k << ", 0, " << spacing << "]";
    s << "]\n    pinned: [0, " << N + 1 << "]\n";
    World w(model_from_yaml(s.str()));
    const double exact = 2.0 * std::sqrt(k / m) * std::sin(mode * M_PI / (2.0 * (N + 1)));
    ASSERT_TRUE(w.set_time_step(1e-3 / exact));
    const int node = 2;  // not a node of the mode's nodal lines for modes 1 and 3 with N = 10
    const double omega =
        measured_omega(w, node, node * spacing, static_cast<int>(6 * 2 * M_PI / 1e-3));
    EXPECT_NEAR(omega / exact, 1.0, 1e-4) << "mode " << mode;
  }
}

TEST(HangingChain, StaticTipDropIsExact) {
  // Top node pinned; spring s from the top carries the weight of the nodes below it, so the
  // tip drops by m g / k * (N - 1) N / 2.
  const int N = 8;
  const double m = 0.05, k = 40.0, g = 9.81, length = 0.7;
  std::ostringstream s;
  s << "gravity: [0, 0, " << -g << "]\nenvironment_damping: 4.0\nbodies:\n"
    << "  - {name: chain, type: rope, nodes: " << N << ", start: [0, 0, 0], end: [0, 0, " << -length
    << "], node_mass: " << m << ", stiffness: " << k << ", pinned: [0]}\n";
  World w(model_from_yaml(s.str()));
  w.step_n(static_cast<int>(40.0 / w.time_step_s()));
  const double drop_exact = m * g / k * (N - 1) * N / 2.0;
  const double drop = -w.state().x(2, N - 1) - length;
  EXPECT_NEAR(drop / drop_exact, 1.0, 1e-9);
  // Each spring's stretch carries exactly the weight below it.
  for (int i = 0; i + 1 < N; ++i) {
    const double l = (w.state().x.col(i) - w.state().x.col(i + 1)).norm();
    EXPECT_NEAR(k * (l - length / (N - 1)), (N - 1 - i) * m * g, 1e-8);
  }
}

std::string free_cube_yaml(const std::string& gravity, const std::string& velocity) {
  return "gravity: " + gravity + "\nbodies:\n  - {name: cube, type: cube, cells: [3, 3, 3], "
         "size: [0.3, 0.3, 0.3], mass: 2.0, stiffness: 800, damping: 0.05, velocity: " +
         velocity + "}\n";
}

TEST(FreeCube, CenterOfMassFollowsBallisticPath) {
  // x_c(t) = x0 + v0 t + g t^2 / 2 exactly: internal forces cancel in pairs, and central
  // differences are exact for motion quadratic in t.
  World w(model_from_yaml(free_cube_yaml("[0, 0, -9.81]", "[0.5, -0.2, 3.0]")));
  const Eigen::Vector3d x0 = w.body_center_of_mass(0);
  const Eigen::Vector3d v0(0.5, -0.2, 3.0), g(0, 0, -9.81);
  for (int n = 0; n < 2000; ++n) ASSERT_TRUE(w.step());
  const double t = w.state().time_s;
  const Eigen::Vector3d expected = x0 + v0 * t + 0.5 * g * t * t;
  EXPECT_LT((w.body_center_of_mass(0) - expected).norm(), 1e-9);
  // The velocity of the centre of mass too.
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  for (int i = 0; i < w.model().node_count(); ++i) p += w.model().mass[i] * w.state().v.col(i);
  EXPECT_LT((p / 2.0 - (v0 + g * t)).norm(), 1e-9);
}

TEST(FreeCube, MomentumIsConservedInZeroGravity) {
  // A cube thrown spinning: nodes get v = v0 + w x r, then deform under the centrifugal load.
  Model model = model_from_yaml(free_cube_yaml("[0, 0, 0]", "[0.1, 0.0, 0.0]"));
  const Eigen::Vector3d spin(0.0, 0.0, 4.0), center(0.15, 0.15, 0.15);
  for (int i = 0; i < model.node_count(); ++i) {
    model.initial_velocities.col(i) += spin.cross(model.initial_positions.col(i) - center);
  }
  World w(std::move(model));
  const Model& m = w.model();
  auto linear = [&] {
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
    for (int i = 0; i < m.node_count(); ++i) p += m.mass[i] * w.state().v.col(i);
    return p;
  };
  // The discrete angular momentum sum m x_{n-1} x x_n / dt is conserved exactly by central
  // differences under central pairwise forces (spring damping acts along the spring too).
  auto angular = [&] {
    Eigen::Vector3d l = Eigen::Vector3d::Zero();
    for (int i = 0; i < m.node_count(); ++i) {
      l += m.mass[i] * w.state().x_prev.col(i).cross(w.state().x.col(i));
    }
    return Eigen::Vector3d(l / w.time_step_s());
  };
  ASSERT_TRUE(w.step());
  const Eigen::Vector3d p0 = linear(), l0 = angular();
  for (int n = 0; n < 5000; ++n) ASSERT_TRUE(w.step());
  EXPECT_LT((linear() - p0).norm(), 1e-10 * p0.norm());
  EXPECT_LT((angular() - l0).norm(), 1e-9 * l0.norm());
  EXPECT_GT(l0.z(), 0.0);
}

// A cloth lying free in zero gravity, stretched 10 % at start so that it oscillates.
World stretched_cloth(const std::string& extra) {
  Model model = model_from_yaml(
      "gravity: [0, 0, 0]\n" + extra +
      "bodies:\n  - {name: c, type: cloth, rows: 8, cols: 8, mass: 0.1, stiffness: 300,"
      " shear: {stiffness: 100}, damping: " + (extra.empty() ? "0" : "0.01") + "}\n");
  model.initial_positions *= 1.1;
  return World(std::move(model));
}

struct EnergyBand {
  double lo = std::numeric_limits<double>::infinity();
  double hi = -std::numeric_limits<double>::infinity();
  double mean = 0.0;
};

// Band and mean of the total energy over `steps` steps.
EnergyBand energy_band(World& w, int steps) {
  EnergyBand b;
  for (int n = 0; n < steps; ++n) {
    EXPECT_TRUE(w.step());
    const double e = w.diagnostics().total_energy_j();
    b.lo = std::min(b.lo, e);
    b.hi = std::max(b.hi, e);
    b.mean += e / steps;
  }
  return b;
}

TEST(Energy, BoundedWithoutDamping) {
  // Central differences are symplectic: without damping the energy oscillates about a conserved
  // value and does not drift. What is measured (kinetic energy from the reported velocities)
  // overestimates the energy of the high modes by O((w dt)^2); as this nonlinear cloth spreads
  // its energy into them the measured mean rises to a plateau of that size and stays there.
  struct Case {
    double fraction;  // of the critical step
    double band;      // allowed |E - E0| / E0
  };
  for (const Case& c : {Case{0.1, 0.03}, Case{0.3, 0.10}}) {
    World w = stretched_cloth("");
    // The scheme in double precision; the float fast path has its own bound
    // (FastPath.EnergyBoundedWithoutDamping in test_fast_path.cpp).
    w.set_fast_path(false);
    ASSERT_TRUE(w.set_time_step(c.fraction * w.critical_time_step_s()));
    const double e0 = w.diagnostics().total_energy_j();
    ASSERT_GT(e0, 0.0);
    std::vector<EnergyBand> windows;
    for (int k = 0; k < 12; ++k) windows.push_back(energy_band(w, 10000));
    double early_max = 0.0, late_max = 0.0;
    for (int k = 0; k < 12; ++k) {
      double& m = k < 6 ? early_max : late_max;
      m = std::max(m, windows[k].mean);
      EXPECT_LT(windows[k].hi / e0, 1.0 + c.band) << c.fraction;
      EXPECT_GT(windows[k].lo / e0, 1.0 - c.band) << c.fraction;
    }
    // A plateau, not a drift: over the second 60 000 steps the mean grows by less than 1 %.
    EXPECT_LT(late_max / early_max, 1.01) << c.fraction;
  }
}

TEST(Energy, NeverGrowsWithDamping) {
  World w = stretched_cloth("environment_damping: 1.0\n");
  double previous = w.diagnostics().total_energy_j();
  const double e0 = previous;
  for (int n = 0; n < 20; ++n) {
    w.step_n(200);
    const double e = w.diagnostics().total_energy_j();
    EXPECT_LE(e, previous * (1.0 + 1e-3)) << "after " << w.state().step << " steps";
    previous = e;
  }
  EXPECT_LT(previous, 0.5 * e0);
}

TEST(Springs, ZeroLengthSpringNeverProducesNaN) {
  // Coincident nodes joined by springs, one with rest length 0 and one with a positive rest
  // length: the first has no direction at all.
  World w(model_from_yaml(R"(
bodies:
  - name: z
    type: custom
    nodes: [[0, 0, 0, 1.0], [0, 0, 0, 1.0], [0, 0, 0, 1.0]]
    springs: [[0, 1, 100, 1.0, 0.0], [1, 2, 100, 1.0, 0.1]]
)"));
  for (int n = 0; n < 1000; ++n) ASSERT_TRUE(w.step());
  EXPECT_TRUE(w.state().x.allFinite());
  EXPECT_TRUE(w.state().v.allFinite());
  const Diagnostics d = w.diagnostics();
  EXPECT_TRUE(std::isfinite(d.total_energy_j()));
  EXPECT_TRUE(std::isfinite(d.max_strain));
}

}  // namespace
}  // namespace mass_spring_sim
