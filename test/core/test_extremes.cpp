// Stability at the extremes: every case either runs stable, or its blow-up is detected within a
// few steps, reported, rolled back and recovered from with smaller steps. Never NaN.
#include <gtest/gtest.h>

#include <cmath>
#include <sstream>

#include "test_util.h"

namespace mass_spring_sim {
namespace {

using test::model_from_yaml;

struct Outcome {
  int good_steps = 0;
  int recoveries = 0;
  bool finite = true;
  double max_abs = 0.0;
};

// Runs `steps` steps; on a detected blow-up recovers and goes on. Checks for NaN after each step.
Outcome run(World& w, int steps) {
  Outcome o;
  for (int n = 0; n < steps && o.recoveries < 20; ++n) {
    if (w.step()) {
      ++o.good_steps;
    } else {
      ++o.recoveries;
      EXPECT_NE(w.recover().find("recovered"), std::string::npos);
    }
    if (!w.state().x.allFinite() || !w.state().v.allFinite()) {
      o.finite = false;
      break;
    }
  }
  o.max_abs = w.state().x.cwiseAbs().maxCoeff();
  const Diagnostics d = w.diagnostics();
  EXPECT_TRUE(std::isfinite(d.total_energy_j()));
  EXPECT_TRUE(std::isfinite(d.max_strain));
  return o;
}

std::string cloth(double stiffness, double node_mass, const std::string& extra = "") {
  std::ostringstream s;
  s << "environment_damping: 0.5\n"
    << extra << "bodies:\n  - {name: c, type: cloth, rows: 8, cols: 8,"
    << " size: [0.5, 0.5], node_mass: " << node_mass << ", stiffness: " << stiffness
    << ", damping: " << 1e-4 * stiffness << ", shear: {stiffness: " << 0.4 * stiffness
    << "}, pinned: [0, 7]}\n";
  return s.str();
}

TEST(Extremes, StiffnessFrom1em3To1e9) {
  for (double k : {1e-3, 1.0, 1e3, 1e6, 1e9}) {
    World w(model_from_yaml(cloth(k, 0.01)));
    const Outcome o = run(w, 3000);
    EXPECT_TRUE(o.finite) << k;
    EXPECT_EQ(o.recoveries, 0) << k;  // the automatic step follows the stiffness
    EXPECT_LT(o.max_abs, 1e3) << k;
  }
}

TEST(Extremes, MassRatioUpTo1e6) {
  // A heavy node hanging from light ones: m from 1e-3 to 1e3 kg.
  World w(model_from_yaml(R"(
bodies:
  - name: chain
    type: custom
    nodes: [[0, 0, 0, 1.0e-3], [0, 0, -0.1, 1.0e-3], [0, 0, -0.2, 1.0e3], [0, 0, -0.3, 1.0e-3]]
    springs: [[0, 1, 1.0e5, 0.1], [1, 2, 1.0e5, 0.1], [2, 3, 1.0e5, 0.1]]
    pinned: [0]
)"));
  const Outcome o = run(w, 20000);
  EXPECT_TRUE(o.finite);
  EXPECT_EQ(o.recoveries, 0);
  // The heavy node sags by its weight over the stiffness (plus the light ones'), about 0.1 m.
  EXPECT_LT(o.max_abs, 1.0);
}

TEST(Extremes, TimeStepsFrom1em3To10TimesCritical) {
  for (double factor : {1e-3, 0.5, 0.99, 1.5, 3.0, 10.0}) {
    World w(model_from_yaml(cloth(500, 0.003)));
    ASSERT_TRUE(w.set_time_step(factor * w.critical_time_step_s()));
    const int steps = factor < 0.01 ? 2000 : 5000;
    const Outcome o = run(w, steps);
    EXPECT_TRUE(o.finite) << factor;
    if (factor < 1.0) {
      EXPECT_EQ(o.recoveries, 0) << factor;
    } else {
      // Detected within a few checks, and recovered: the run goes on at a stable step.
      EXPECT_GE(o.recoveries, 1) << factor;
      EXPECT_LE(o.recoveries, 3) << factor;
      EXPECT_LE(w.time_step_s(), w.critical_time_step_s()) << factor;
      EXPECT_GE(o.good_steps, steps - 200 * o.recoveries) << factor;
    }
    EXPECT_LT(o.max_abs, 100.0) << factor;
  }
}

TEST(Extremes, ZeroLengthAndCoincidentNodeSprings) {
  World w(model_from_yaml(R"(
bodies:
  - name: z
    type: custom
    nodes: [[0, 0, 1, 0.01], [0, 0, 1, 0.01], [0, 0, 1, 0.01], [0.1, 0, 1, 0.01]]
    springs: [[0, 1, 500, 0.1, 0.0], [1, 2, 500, 0.1, 0.05], [2, 3, 500, 0.1], [0, 3, 500, 0.1]]
    pinned: [0]
)"));
  const Outcome o = run(w, 20000);
  EXPECT_TRUE(o.finite);
  EXPECT_LT(o.max_abs, 10.0);
}

TEST(Extremes, HundredfoldStretchFromATeleportedGrab) {
  World w(model_from_yaml(cloth(500, 0.003)));
  w.step_n(100);
  // The corner 63 jumps 50 m away (the cloth is 0.5 m): its springs stretch 100x at once.
  ASSERT_TRUE(w.grab("c", 63, Eigen::Vector3d(50.0, 0.0, 0.0)));
  const Outcome o = run(w, 5000);
  EXPECT_TRUE(o.finite);
  EXPECT_EQ(w.state().x.col(63), Eigen::Vector3d(50.0, 0.0, 0.0));
  EXPECT_GT(w.diagnostics().max_strain, 10.0);
  ASSERT_TRUE(w.release("c", 63));
  const Outcome after = run(w, 5000);
  EXPECT_TRUE(after.finite);
}

TEST(Extremes, VerySmallMasses) {
  World w(model_from_yaml(cloth(10, 1e-9)));
  EXPECT_LT(w.time_step_s(), 1e-4);
  const Outcome o = run(w, 3000);
  EXPECT_TRUE(o.finite);
  EXPECT_EQ(o.recoveries, 0);
}

TEST(Extremes, FarFromTheOrigin) {
  // A chain 10^6 m from the origin settles where the same chain at the origin does, within the
  // limit that the precision of its coordinates sets (below). (A falling cloth would not do as a
  // test: its flutter amplifies any rounding difference.)
  const char* chain = R"(
environment_damping: 3
bodies: [{name: r, type: rope, nodes: 8, start: [0, 0, 0], end: [0.7, 0, 0], node_mass: 0.01,
          stiffness: 50, damping: 0.01, pinned: [0]}])";
  World near(model_from_yaml(chain));
  Model far_model = model_from_yaml(chain);
  far_model.initial_positions.array() += 1e6;
  World far(std::move(far_model));
  const int steps = static_cast<int>(20.0 / near.time_step_s());
  ASSERT_EQ(near.step_n(steps), steps);
  ASSERT_EQ(far.step_n(steps), steps);
  const double diff =
      ((far.state().x.array() - 1e6).matrix() - near.state().x).cwiseAbs().maxCoeff();
  // At 10^6 m a coordinate's ulp is 1.2e-10 m, and an update u_{t+dt} - u_t smaller than half of
  // it is lost: the slowest mode (omega_1 dt ~ 1e-2 here) stops creeping toward equilibrium
  // when dt^2 a < ulp/2, i.e. ulp / (omega_1 dt)^2 ~ 1e-6..1e-5 m short of it. Measured:
  // 9.5e-6 m. (Coordinates relative to a per-body origin would remove this.)
  EXPECT_LT(diff, 5e-5);
  EXPECT_LT(near.state().v.cwiseAbs().maxCoeff(), 1e-9);  // both settled
  EXPECT_LT(near.state().x(2, 7), -0.5);  // it did swing down
}

TEST(Extremes, TenMillionStepsWithBoundedEnergy) {
  // An undamped dumbbell spinning and vibrating in zero gravity, 10^7 steps.
  Model m = model_from_yaml(R"(
gravity: [0, 0, 0]
bodies:
  - name: d
    type: custom
    nodes: [[0, 0, 0, 0.1], [0.11, 0, 0, 0.1]]
    springs: [[0, 1, 100, 0, 0.1]]
)");
  m.initial_velocities.col(0) = Eigen::Vector3d(0, -0.5, 0);
  m.initial_velocities.col(1) = Eigen::Vector3d(0, 0.5, 0);
  World w(std::move(m));
  const double e0 = w.diagnostics().total_energy_j();
  double hi = e0, lo = e0;
  for (int block = 0; block < 1000; ++block) {
    ASSERT_EQ(w.step_n(10000), 10000);
    const double e = w.diagnostics().total_energy_j();
    hi = std::max(hi, e);
    lo = std::min(lo, e);
  }
  EXPECT_EQ(w.state().step, 10000000);
  EXPECT_LT(hi / e0, 1.2);
  EXPECT_GT(lo / e0, 0.8);
  EXPECT_EQ(w.instability_events(), 0);
}

}  // namespace
}  // namespace mass_spring_sim
