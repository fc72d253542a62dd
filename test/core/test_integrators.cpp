// The integrator ladder: orders of accuracy, measured stability limits against theory,
// unconditional stability of the implicit methods, switching mid-run, and allocation-free steps.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <sstream>
#include <string>
#include <utility>

#include "alloc_counter.h"
#include "fast_path/thread_choice.h"
#include "test_util.h"

namespace mass_spring_sim {
namespace {

using test::model_from_yaml;

const IntegratorType kAll[] = {
    IntegratorType::kCentralDifference,  IntegratorType::kSymplecticEuler,
    IntegratorType::kVelocityVerlet,     IntegratorType::kRk4,
    IntegratorType::kImplicitEuler,      IntegratorType::kProjectiveDynamics,
    IntegratorType::kVertexBlockDescent, IntegratorType::kBdf2};

// Damped oscillator: mass 0.5 kg on a 200 N/m spring to a pin, 5 cm from rest, environmental
// damping c = 1/s (zeta = 0.025): y = a0 e^{-zeta w t} (cos(wd t) + zeta w / wd sin(wd t)).
// Largest position error over 1 s.
double oscillator_error(IntegratorType type, double dt) {
  World w(model_from_yaml(
      "gravity: [0, 0, 0]\nenvironment_damping: 1.0\nprojective_iterations: 200\n"
      "vbd_iterations: 200\nbodies:\n"
      "  - name: o\n    type: custom\n    nodes: [[0, 0, 0, 1.0], [1.05, 0, 0, 0.5]]\n"
      "    springs: [[0, 1, 200, 0, 1.0]]\n    pinned: [0]\n"));
  w.set_integrator(type);
  EXPECT_TRUE(w.set_time_step(dt));
  const double w0 = 20.0, zeta = 1.0 / (2.0 * w0), wd = w0 * std::sqrt(1.0 - zeta * zeta);
  double err = 0.0;
  const int steps = static_cast<int>(std::lround(1.0 / dt));
  for (int n = 0; n < steps; ++n) {
    EXPECT_TRUE(w.step());
    const double t = w.state().time_s;
    const double exact = 0.05 * std::exp(-zeta * w0 * t) *
                         (std::cos(wd * t) + zeta * w0 / wd * std::sin(wd * t));
    err = std::max(err, std::abs(w.state().x(0, 1) - 1.0 - exact));
  }
  return err;
}

TEST(Ladder, OrdersOfAccuracyOnTheDampedOscillator) {
  struct Expect {
    IntegratorType type;
    double order;
  };
  for (const Expect& e :
       {Expect{IntegratorType::kCentralDifference, 2}, Expect{IntegratorType::kSymplecticEuler, 1},
        Expect{IntegratorType::kVelocityVerlet, 2}, Expect{IntegratorType::kRk4, 4},
        Expect{IntegratorType::kImplicitEuler, 1}, Expect{IntegratorType::kProjectiveDynamics, 1},
        Expect{IntegratorType::kVertexBlockDescent, 1}, Expect{IntegratorType::kBdf2, 2}}) {
    const double dt = e.order == 4 ? 4e-3 : 5e-4;
    const double e1 = oscillator_error(e.type, dt);
    const double e2 = oscillator_error(e.type, dt / 2);
    const double measured = std::log2(e1 / e2);
    EXPECT_NEAR(measured, e.order, 0.15) << integrator_name(e.type) << ": " << e1 << " -> " << e2;
  }
}

// Fixed-fixed chain of N masses, started in its top mode with a tiny amplitude (linear regime).
// True if `steps` steps at dt = factor * (2 / omega_max) stay bounded.
bool chain_stable(IntegratorType type, double omega_dt, int steps) {
  const int N = 12;
  const double m = 0.02, k = 50.0, spacing = 0.05, amplitude = 1e-7;
  std::ostringstream s;
  s << "gravity: [0, 0, 0]\nmax_time_step: 10\nbodies:\n  - name: chain\n    type: custom\n"
    << "    nodes: [";
  for (int i = 0; i <= N + 1; ++i) {
    const double u = (i == 0 || i == N + 1) ? 0.0 : amplitude * std::sin(i * N * M_PI / (N + 1));
    s << (i ? ", " : "") << "[" << i * spacing + u << ", 0, 0, " << m << "]";
  }
  s << "]\n    springs: [";
  for (int i = 0; i <= N; ++i)
    s << (i ? ", " : "") << "[" << i << ", " << i + 1 << ", " << k << ", 0, " << spacing << "]";
  s << "]\n    pinned: [0, " << N + 1 << "]\n";
  World w(model_from_yaml(s.str()));
  w.set_integrator(type);
  const double omega_max = 2.0 * std::sqrt(k / m) * std::sin(N * M_PI / (2.0 * (N + 1)));
  EXPECT_TRUE(w.set_time_step(omega_dt / omega_max));
  for (int n = 0; n < steps; ++n) {
    if (!w.step()) return false;
    for (int i = 1; i <= N; ++i) {
      if (std::abs(w.state().x(0, i) - i * spacing) > 100 * amplitude) return false;
    }
  }
  return true;
}

double measured_limit(IntegratorType type) {
  double lo = 0.5, hi = 4.0;  // omega dt
  for (int it = 0; it < 30; ++it) {
    const double mid = 0.5 * (lo + hi);
    (chain_stable(type, mid, 3000) ? lo : hi) = mid;
  }
  return lo;
}

// A cloth 7 x 7 pinned at its four corners, every node nudged by up to 1e-7 m (every mode,
// the top one included). omega_max from a dense eigen-solve.
bool cloth_stable(IntegratorType type, double omega_dt, int steps, double* omega_max) {
  Model m = model_from_yaml(R"(
gravity: [0, 0, 0]
max_time_step: 10
bodies:
  - {name: c, type: cloth, rows: 7, cols: 7, size: [0.6, 0.6], node_mass: 0.01, stiffness: 100,
     shear: {stiffness: 40}, pinned: [0, 6, 42, 48]})");
  const Matrix3Xd rest = m.initial_positions;
  for (int i = 0; i < m.node_count(); ++i) {
    m.initial_positions.col(i) += 1e-7 * Eigen::Vector3d(std::sin(7.0 * i), std::cos(3.0 * i), 0.0);
  }
  World w(std::move(m));
  *omega_max = test::dense_omega_max(w.active_springs(), w.model().mass, w.state().pinned, rest);
  w.set_integrator(type);
  EXPECT_TRUE(w.set_time_step(omega_dt / *omega_max));
  for (int n = 0; n < steps; ++n) {
    if (!w.step()) return false;
    if ((w.state().x - rest).cwiseAbs().maxCoeff() > 1e-5) return false;
  }
  return true;
}

double measured_cloth_limit(IntegratorType type) {
  double lo = 0.5, hi = 4.0, omega = 0.0;
  for (int it = 0; it < 30; ++it) {
    const double mid = 0.5 * (lo + hi);
    (cloth_stable(type, mid, 3000, &omega) ? lo : hi) = mid;
  }
  return lo;
}

TEST(Ladder, MeasuredStabilityLimitsOnAClothMatchTheory) {
  EXPECT_NEAR(measured_cloth_limit(IntegratorType::kCentralDifference) / 2.0, 1.0, 0.02);
  EXPECT_NEAR(measured_cloth_limit(IntegratorType::kSymplecticEuler) / 2.0, 1.0, 0.02);
  EXPECT_NEAR(measured_cloth_limit(IntegratorType::kVelocityVerlet) / 2.0, 1.0, 0.02);
  EXPECT_NEAR(measured_cloth_limit(IntegratorType::kRk4) / (2.0 * std::sqrt(2.0)), 1.0, 0.02);
}

TEST(Ladder, MeasuredStabilityLimitsMatchTheory) {
  // Largest stable omega dt found by bisection on an undamped chain, against the linear
  // analysis: 2 for central difference, symplectic Euler and velocity Verlet, 2 sqrt(2) for RK4.
  EXPECT_NEAR(measured_limit(IntegratorType::kCentralDifference) / 2.0, 1.0, 0.02);
  EXPECT_NEAR(measured_limit(IntegratorType::kSymplecticEuler) / 2.0, 1.0, 0.02);
  EXPECT_NEAR(measured_limit(IntegratorType::kVelocityVerlet) / 2.0, 1.0, 0.02);
  EXPECT_NEAR(measured_limit(IntegratorType::kRk4) / (2.0 * std::sqrt(2.0)), 1.0, 0.02);
  // And each method's critical step knows its own limit.
  for (IntegratorType t : kAll) {
    World w(model_from_yaml(
        "bodies: [{name: r, type: rope, nodes: 4, node_mass: 0.1, stiffness: 10}]"));
    w.set_integrator(t);
    const double omega = w.stability().omega_max_rad_per_s;
    const double expected = t == IntegratorType::kRk4 ? 2.0 * std::sqrt(2.0) / omega
                            : (t == IntegratorType::kImplicitEuler ||
                               t == IntegratorType::kProjectiveDynamics ||
                               t == IntegratorType::kVertexBlockDescent ||
                               t == IntegratorType::kBdf2)
                                ? std::numeric_limits<double>::infinity()
                                : 2.0 / omega;
    EXPECT_EQ(w.critical_time_step_s(), expected) << integrator_name(t);
  }
}

// One node of 0.01 kg on a 100 N/m spring from a pin (omega = 100 rad/s), with spring damping
// d = 2 xi sqrt(k m), `stretch` m off its rest length of 0.1 m.
std::string damped_spring(double xi, double stretch) {
  std::ostringstream s;
  s.precision(17);  // the 1e-7 m of the stretch
  s << "gravity: [0, 0, 0]\nmax_time_step: 10\nbodies:\n  - name: s\n    type: custom\n"
    << "    nodes: [[0, 0, 0, 0.01], [" << 0.1 + stretch << ", 0, 0, 0.01]]\n"
    << "    springs: [[0, 1, 100, " << 2.0 * xi * std::sqrt(100.0 * 0.01) << ", 0.1]]\n"
    << "    pinned: [0]\n";
  return s.str();
}

// damped_spring started 1e-7 m off its rest length: true if `steps` steps at
// dt = omega_dt / omega stay within 1e-5 m.
bool damped_spring_stable(IntegratorType type, double xi, double omega_dt, int steps) {
  World w(model_from_yaml(damped_spring(xi, 1e-7)));
  w.set_integrator(type);
  EXPECT_TRUE(w.set_time_step(omega_dt / 100.0));
  for (int n = 0; n < steps; ++n) {
    if (!w.step()) return false;
    if (std::abs(w.state().x(0, 1) - 0.1) > 1e-5) return false;
  }
  return true;
}

TEST(Ladder, DampedStabilityLimitsMatchTheoryAndTheCriticalStep) {
  // The largest stable omega dt of a damped spring, by bisection, against each method's bound
  // and its critical step: 2 (sqrt(1 + xi^2) - xi) for central difference (lagged damping) and
  // symplectic Euler; 2 (sqrt(1 + 4 xi^2) - 2 xi) for velocity Verlet, whose predictor velocity
  // in the damping doubles its effect. With the central-difference bound velocity Verlet blew
  // up at its automatic step on the 128^2 benchmark cloth (top-mode xi about 0.9).
  for (double xi : {0.3, 0.9, 3.0}) {
    const double lagged = 2.0 * (std::sqrt(1.0 + xi * xi) - xi);
    const double predicted = 2.0 * (std::sqrt(1.0 + 4.0 * xi * xi) - 2.0 * xi);
    const std::pair<IntegratorType, double> cases[] = {
        {IntegratorType::kCentralDifference, lagged},
        {IntegratorType::kSymplecticEuler, lagged},
        {IntegratorType::kVelocityVerlet, predicted}};
    for (const auto& [type, bound] : cases) {
      double lo = 0.01, hi = 4.0;
      for (int it = 0; it < 30; ++it) {
        const double mid = 0.5 * (lo + hi);
        (damped_spring_stable(type, xi, mid, 3000) ? lo : hi) = mid;
      }
      EXPECT_NEAR(lo / bound, 1.0, 0.02) << integrator_name(type) << " xi " << xi;
      World w(model_from_yaml(damped_spring(xi, 0.0)));
      w.set_integrator(type);
      EXPECT_NEAR(w.critical_time_step_s() * 100.0 / bound, 1.0, 1e-9)
          << integrator_name(type) << " xi " << xi;
    }
  }
}

TEST(Ladder, ImplicitMethodsAreStableFarBeyondTheExplicitLimit) {
  const char* stiff = R"(
environment_damping: 0.5
bodies:
  - {name: c, type: cloth, rows: 12, cols: 12, mass: 0.1, stiffness: 100000, damping: 0.5,
     shear: {stiffness: 40000}, pinned: [0, 11]})";
  for (IntegratorType t : {IntegratorType::kImplicitEuler, IntegratorType::kProjectiveDynamics,
                           IntegratorType::kVertexBlockDescent, IntegratorType::kBdf2}) {
    World explicit_world(model_from_yaml(stiff));
    const double dt_cr = explicit_world.critical_time_step_s();
    for (double factor : {10.0, 100.0}) {
      World w(model_from_yaml(stiff));
      w.set_integrator(t);
      ASSERT_TRUE(w.set_time_step(factor * dt_cr));
      EXPECT_EQ(w.step_n(300), 300) << integrator_name(t) << " at " << factor << " dt_cr";
      EXPECT_TRUE(w.state().x.allFinite());
      // Hangs below its pins, not flung away: within the cloth's size of where it started.
      EXPECT_LT((w.body_center_of_mass(0) - Eigen::Vector3d(0.5, 0.5, 0)).norm(), 1.0);
      EXPECT_EQ(w.instability_events(), 0);
    }
  }
}

TEST(Ladder, EveryMethodHangsTheChainAtTheExactStaticDrop) {
  // The static answer does not depend on the method: m g / k * (N - 1) N / 2.
  for (IntegratorType t : kAll) {
    World w(model_from_yaml(
        "environment_damping: 4\nprojective_iterations: 50\nvbd_iterations: 50\nbodies: [{name: c, "
        "type: rope, "
        "nodes: 6, start: [0, 0, 0], end: [0, 0, -0.5], node_mass: 0.05, stiffness: 40, "
        "pinned: [0]}]"));
    w.set_integrator(t);
    w.step_n(static_cast<int>(30.0 / w.time_step_s()));
    const double drop = -w.state().x(2, 5) - 0.5;
    EXPECT_NEAR(drop / (0.05 * 9.81 / 40 * 15), 1.0, 1e-4) << integrator_name(t);
  }
}

TEST(Ladder, SwitchingMidRunKeepsTheState) {
  World w(model_from_yaml(R"(
environment_damping: 0.3
bodies:
  - {name: c, type: cloth, rows: 10, cols: 10, mass: 0.1, stiffness: 300, damping: 0.02,
     pinned: [0, 9]})"));
  w.step_n(300);
  for (IntegratorType t : {IntegratorType::kRk4, IntegratorType::kProjectiveDynamics,
                           IntegratorType::kVertexBlockDescent, IntegratorType::kBdf2,
                           IntegratorType::kImplicitEuler, IntegratorType::kVelocityVerlet,
                           IntegratorType::kSymplecticEuler, IntegratorType::kCentralDifference}) {
    const Matrix3Xd x = w.state().x, v = w.state().v;
    w.set_integrator(t);
    EXPECT_EQ(w.integrator(), t);
    EXPECT_EQ(w.state().x, x);  // switching changes nothing but the method
    EXPECT_EQ(w.state().v, v);
    ASSERT_TRUE(w.step());
    // The next step continues the motion: each node moves about v dt.
    const double dt = w.time_step_s();
    const double moved = (w.state().x - x).colwise().norm().maxCoeff();
    EXPECT_LE(moved, v.colwise().norm().maxCoeff() * dt * 1.5 + 9.81 * dt * dt * 10)
        << integrator_name(t);
    EXPECT_EQ(w.step_n(200), 200) << integrator_name(t);
  }
}

TEST(Ladder, ExplicitStepsAllocateNothing) {
  // Once a scene is built, a step of an explicit method allocates no heap memory. (The counter
  // counts: building a world allocates.)
  const std::size_t at_start = test::allocation_count();
  World probe(
      model_from_yaml("bodies: [{name: r, type: rope, nodes: 3, node_mass: 1, stiffness: 1}]"));
  EXPECT_GT(test::allocation_count(), at_start + 10);
  for (IntegratorType t : {IntegratorType::kCentralDifference, IntegratorType::kSymplecticEuler,
                           IntegratorType::kVelocityVerlet, IntegratorType::kRk4}) {
    World w(model_from_yaml(R"(
environment_damping: 0.3
bodies:
  - {name: c, type: cloth, rows: 16, cols: 16, mass: 0.1, stiffness: 300, damping: 0.02,
     shear: {stiffness: 100}, pinned: [0, 15]})"));
    w.set_integrator(t);
    w.step_n(10);
    const std::size_t before = test::allocation_count();
    w.step_n(1000);  // includes the periodic blow-up checks and snapshots
    EXPECT_EQ(test::allocation_count() - before, 0u) << integrator_name(t);
  }
}

TEST(Ladder, TwoThreadsGiveBitIdenticalResults) {
  // Each node gathers its springs in a fixed order, so the thread count cannot change a sum.
  const char* scene = R"(
environment_damping: 0.3
bodies:
  - {name: c, type: cloth, rows: 24, cols: 24, mass: 0.1, stiffness: 300, damping: 0.02,
     shear: {stiffness: 100}, pinned: [0, 23]})";
  World one(model_from_yaml(scene)), two(model_from_yaml(scene));
  ASSERT_TRUE(two.set_threads(2));
  ASSERT_EQ(one.step_n(200), 200);
  ASSERT_EQ(two.step_n(200), 200);
  EXPECT_EQ(one.state().x, two.state().x);
  EXPECT_EQ(one.state().v, two.state().v);
  EXPECT_FALSE(one.set_threads(0).ok);
  // The general path (OpenMP chunks), past the first trial of its ThreadChoice (steps 1025-1088
  // run on the other count), so that the steps mix both.
  World general_one(model_from_yaml(scene)), general_two(model_from_yaml(scene));
  general_one.set_fast_path(false);
  general_two.set_fast_path(false);
  ASSERT_TRUE(general_two.set_threads(2));
  const int steps = ThreadChoice::kMinWindow + ThreadChoice::kTrialSteps + 112;
  ASSERT_EQ(general_one.step_n(steps), steps);
  ASSERT_EQ(general_two.step_n(steps), steps);
  EXPECT_EQ(general_one.state().x, general_two.state().x);
  EXPECT_EQ(general_one.state().v, general_two.state().v);
}

TEST(Ladder, EveryNameParses) {
  for (IntegratorType t : kAll) {
    IntegratorType back;
    ASSERT_TRUE(parse_integrator(integrator_name(t), &back));
    EXPECT_EQ(back, t);
  }
  World w(
      model_from_yaml("bodies: [{name: r, type: rope, nodes: 3, node_mass: 0.1, stiffness: 10}]"));
  const Status s = w.set_integrator("leapfrog");
  EXPECT_FALSE(s.ok);
  EXPECT_NE(s.message.find("unknown integrator 'leapfrog' (expected one of: central_difference, "
                           "symplectic_euler, velocity_verlet, rk4, implicit_euler, "
                           "projective_dynamics, vbd, bdf2)"),
            std::string::npos)
      << s.message;
  EXPECT_EQ(w.integrator(), IntegratorType::kCentralDifference);
  EXPECT_FALSE(w.set_projective_iterations(0).ok);
}

}  // namespace
}  // namespace mass_spring_sim
