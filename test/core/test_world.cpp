// Operations on a running world: pin, grab, release, cut, reset, and every kind of bad input
// (rejected with a message naming it, and nothing changes).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "test_util.h"

namespace mass_spring_sim {
namespace {

using test::model_from_yaml;

const char* kCloth = R"(
environment_damping: 0.5
bodies:
  - {name: cloth, type: cloth, rows: 10, cols: 10, size: [0.9, 0.9], origin: [0, 0, 1],
     mass: 0.1, stiffness: 200, damping: 0.01, shear: {stiffness: 80}, pinned: [0, 9]}
  - {name: rope, type: rope, nodes: 5, start: [2, 0, 1], end: [2, 0, 0], mass: 0.05,
     stiffness: 100, pinned: [0]})";

// Everything a failed operation must leave alone.
struct Snapshot {
  explicit Snapshot(const World& w)
      : x(w.state().x), x_prev(w.state().x_prev), pinned(w.state().pinned),
        alive(w.state().alive), grabbed(w.state().grabbed), springs(w.active_springs().size()),
        dt(w.time_step_s()), step(w.state().step) {}
  bool operator==(const Snapshot& o) const {
    return x == o.x && x_prev == o.x_prev && pinned == o.pinned && alive == o.alive &&
           grabbed == o.grabbed && springs == o.springs && dt == o.dt && step == o.step;
  }
  Matrix3Xd x, x_prev;
  std::vector<std::uint8_t> pinned, alive, grabbed;
  int springs;
  double dt;
  std::int64_t step;
};

void expect_rejected(World& w, const Status& s, const std::string& needle, const Snapshot& before) {
  EXPECT_FALSE(s.ok);
  EXPECT_NE(s.message.find(needle), std::string::npos) << "message: " << s.message;
  EXPECT_TRUE(Snapshot(w) == before) << "a rejected operation changed the world: " << s.message;
}

TEST(Pin, PinnedNodesHoldExactly) {
  World w(model_from_yaml(kCloth));
  const Eigen::Vector3d corner0 = w.state().x.col(0), corner9 = w.state().x.col(9);
  ASSERT_EQ(w.step_n(2000), 2000);
  EXPECT_EQ(w.state().x.col(0), corner0);
  EXPECT_EQ(w.state().x.col(9), corner9);
  EXPECT_EQ(w.state().v.col(0), Eigen::Vector3d::Zero());
  // The free corner fell.
  EXPECT_LT(w.state().x(2, 99), 0.5);
}

TEST(Pin, UnpinLetsTheNodeFallAndPinWithPositionMovesIt) {
  World w(model_from_yaml(kCloth));
  ASSERT_TRUE(w.pin("cloth", {9}, false));
  EXPECT_EQ(w.state().pinned[9], 0);
  w.step_n(500);
  EXPECT_LT(w.state().x(2, 9), 0.99);
  const Eigen::Vector3d target(0.5, 0.5, 1.5);
  ASSERT_TRUE(w.pin("cloth", {9}, true, {target}));
  ASSERT_TRUE(w.step());
  EXPECT_EQ(w.state().x.col(9), target);
  w.step_n(100);
  EXPECT_EQ(w.state().x.col(9), target);
  EXPECT_EQ(w.diagnostics().pinned_nodes, 3);  // cloth 0, 9 and the rope's top
}

TEST(Pin, RejectsBadInputAndChangesNothing) {
  World w(model_from_yaml(kCloth));
  w.step_n(10);
  const Snapshot before(w);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  expect_rejected(w, w.pin("sheet", {1}, true), "unknown body 'sheet'", before);
  expect_rejected(w, w.pin("cloth", {1, 100}, true), "node index 100 out of range", before);
  expect_rejected(w, w.pin("cloth", {-1}, true), "node index -1 out of range", before);
  expect_rejected(w, w.pin("cloth", {}, true), "nodes: empty", before);
  expect_rejected(w, w.pin("cloth", {1, 2}, true, {Eigen::Vector3d(0, 0, 0)}),
                  "positions: 1 given for 2", before);
  expect_rejected(w, w.pin("cloth", {1}, true, {Eigen::Vector3d(0, nan, 0)}),
                  "positions[0]: must be finite and within 1e+09 m, got (0, nan, 0)", before);
  // Finite but absurd: 1e300 m would overflow squared lengths and energies to Inf.
  expect_rejected(
      w, w.pin("cloth", {1, 2}, true, {Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, -1e300)}),
      "positions[1]: must be finite and within 1e+09 m, got (0, 0, -1e+300)", before);
  // A list longer than the body (100 nodes) can only repeat nodes: refused before the loop.
  expect_rejected(w, w.pin("cloth", std::vector<int>(101, 1), true),
                  "nodes: 101 given, more than the 100 nodes of body 'cloth'", before);
  expect_rejected(w, w.pin("cloth", {1}, false, {Eigen::Vector3d(0, 0, 0)}),
                  "only allowed when pinning", before);
}

TEST(Grab, NodeFollowsTheTargetUntilReleased) {
  World w(model_from_yaml(kCloth));
  const Eigen::Vector3d target(0.45, 0.45, 1.3);
  ASSERT_TRUE(w.grab("cloth", 55, target));
  ASSERT_TRUE(w.step());
  EXPECT_EQ(w.state().x.col(55), target);
  w.step_n(300);
  EXPECT_EQ(w.state().x.col(55), target);
  // Moving the target moves the node on the next step: a prescribed displacement.
  const Eigen::Vector3d target2(0.5, 0.4, 1.2);
  ASSERT_TRUE(w.grab("cloth", 55, target2));
  ASSERT_TRUE(w.step());
  EXPECT_EQ(w.state().x.col(55), target2);
  EXPECT_EQ(w.diagnostics().grabbed_nodes, 1);
  ASSERT_TRUE(w.release("cloth", 55));
  w.step_n(200);
  EXPECT_LT(w.state().x(2, 55), 1.2);  // falls once released
  EXPECT_EQ(w.diagnostics().grabbed_nodes, 0);
}

TEST(Grab, ReleasingAPinnedNodeKeepsItPinnedWhereLetGo) {
  World w(model_from_yaml(kCloth));
  const Eigen::Vector3d target(0.0, -0.2, 1.1);
  ASSERT_TRUE(w.grab("cloth", 0, target));
  w.step_n(20);
  ASSERT_TRUE(w.release("cloth", 0));
  w.step_n(50);
  EXPECT_EQ(w.state().x.col(0), target);
}

TEST(Grab, RejectsBadInputAndChangesNothing) {
  World w(model_from_yaml(kCloth));
  const Snapshot before(w);
  const double inf = std::numeric_limits<double>::infinity();
  expect_rejected(w, w.grab("cloth", 100, Eigen::Vector3d::Zero()), "out of range", before);
  expect_rejected(w, w.grab("cloth", 3, Eigen::Vector3d(inf, 0, 0)),
                  "target: must be finite and within 1e+09 m, got (inf, 0, 0)", before);
  expect_rejected(w, w.grab("cloth", 3, Eigen::Vector3d(0, 2e9, 0)),
                  "target: must be finite and within 1e+09 m, got (0, 2e+09, 0)", before);
  expect_rejected(w, w.grab("nope", 3, Eigen::Vector3d::Zero()), "unknown body 'nope'", before);
  expect_rejected(w, w.release("cloth", 3), "node 3 of body 'cloth' is not grabbed", before);
  expect_rejected(w, w.release("rope", 7), "node index 7 out of range for body 'rope'", before);
  // The bound itself is allowed.
  EXPECT_TRUE(w.grab("cloth", 3, Eigen::Vector3d(0, 0, -1e9)));
}

TEST(Cut, RemovesExactlyTheTouchingSpringsAndTriangles) {
  World w(model_from_yaml(kCloth));
  const int springs_before = w.active_springs().size();
  const int triangles_before = static_cast<int>(w.live_triangles().size());
  int removed = -1;
  // Interior node (4, 4) = 44: 4 edge springs, 4 shear springs, 6 triangles.
  ASSERT_TRUE(w.cut("cloth", {44}, &removed));
  EXPECT_EQ(removed, 8);
  EXPECT_EQ(w.active_springs().size(), springs_before - 8);
  EXPECT_EQ(static_cast<int>(w.live_triangles().size()), triangles_before - 6);
  for (int s = 0; s < w.active_springs().size(); ++s) {
    EXPECT_NE(w.active_springs().i[s], 44);
    EXPECT_NE(w.active_springs().j[s], 44);
  }
  // A neighbour next to the hole: 45 lost the spring to 44 already, so it takes 7 with it.
  ASSERT_TRUE(w.cut("cloth", {45}, &removed));
  EXPECT_EQ(removed, 7);
  EXPECT_EQ(w.diagnostics().live_nodes, 100 + 5 - 2);
  // Other indices keep their meaning: node 46 is still (4, 6).
  EXPECT_NEAR(w.state().x(0, 46), 0.6, 0.2);
  ASSERT_EQ(w.step_n(500), 500);
  EXPECT_TRUE(w.state().x.allFinite());
}

TEST(Cut, RejectsCutNodesAndBadIndices) {
  World w(model_from_yaml(kCloth));
  ASSERT_TRUE(w.cut("cloth", {12}, nullptr));
  const Snapshot before(w);
  expect_rejected(w, w.cut("cloth", {12}, nullptr), "node 12 of body 'cloth' was cut", before);
  expect_rejected(w, w.cut("cloth", {13, 1000}, nullptr), "node index 1000", before);
  expect_rejected(w, w.pin("cloth", {12}, true), "was cut", before);
  expect_rejected(w, w.grab("cloth", 12, Eigen::Vector3d::Zero()), "was cut", before);
}

TEST(Cut, CuttingAPinnedCornerFreesTheCloth) {
  World w(model_from_yaml(kCloth));
  ASSERT_TRUE(w.cut("cloth", {0, 9}, nullptr));
  w.step_n(1000);
  EXPECT_LT(w.body_center_of_mass(0).z(), 0.0);  // the whole cloth falls
  EXPECT_EQ(w.diagnostics().pinned_nodes, 1);     // the rope's top only
}

TEST(Reset, BackToTheInitialScene) {
  World w(model_from_yaml(kCloth));
  ASSERT_TRUE(w.cut("cloth", {44}, nullptr));
  ASSERT_TRUE(w.grab("cloth", 50, Eigen::Vector3d(0, 0, 2)));
  ASSERT_TRUE(w.pin("rope", {0}, false));
  w.step_n(100);
  w.reset();
  EXPECT_EQ(w.state().x, w.model().initial_positions);
  EXPECT_EQ(w.state().step, 0);
  EXPECT_EQ(w.state().time_s, 0.0);
  EXPECT_EQ(w.state().pinned, w.model().initially_pinned);
  EXPECT_EQ(w.active_springs().size(), w.model().spring_count());
  const Diagnostics d = w.diagnostics();
  EXPECT_EQ(d.live_nodes, 105);
  EXPECT_EQ(d.grabbed_nodes, 0);
}

TEST(CriticalStep, ReestimatedWhenPinsCutsAndParametersChange) {
  World w(model_from_yaml(kCloth));
  const double dt0 = w.critical_time_step_s();
  ASSERT_TRUE(w.set_spring_scale("cloth", 4.0, 1.0));
  EXPECT_LT(w.critical_time_step_s(), 0.6 * dt0);  // 4x stiffer: about half the step
  EXPECT_NEAR(w.time_step_s(), 0.9 * w.critical_time_step_s(), 1e-15);
  ASSERT_TRUE(w.set_spring_scale("cloth", 1.0, 1.0));
  EXPECT_NEAR(w.critical_time_step_s(), dt0, 1e-15);
  // Cutting every interior node leaves only border springs: fewer springs per node.
  std::vector<int> interior;
  for (int r = 1; r < 9; ++r)
    for (int c = 1; c < 9; ++c) interior.push_back(r * 10 + c);
  ASSERT_TRUE(w.cut("cloth", interior, nullptr));
  EXPECT_GT(w.critical_time_step_s(), dt0);
  // Bad parameters are rejected.
  const Snapshot before(w);
  expect_rejected(w, w.set_spring_scale("cloth", -1.0, 1.0), "stiffness_scale: must be > 0, got -1",
                  before);
  expect_rejected(w, w.set_spring_scale("cloth", 1.0, std::nan("")), "damping_scale", before);
  expect_rejected(w, w.set_safety_factor(1.5), "safety_factor: must be in (0, 1], got 1.5", before);
  expect_rejected(w, w.set_environment_damping(-0.1), "environment_damping: must be >= 0", before);
  expect_rejected(w, w.set_time_step(0.0), "time_step: must be > 0", before);
}

TEST(Tuning, ChecksAgreeWithTheSettersAndTheGettersShowWhatIsInForce) {
  World w(model_from_yaml(kCloth));
  EXPECT_EQ(w.environment_damping_per_s(), 0.5);  // the scene's
  EXPECT_EQ(w.safety_factor(), 0.9);              // the default
  EXPECT_EQ(w.stiffness_scale(0), 1.0);
  EXPECT_EQ(w.damping_scale(1), 1.0);
  // The checks answer exactly what the setters answer, and change nothing.
  const Snapshot before(w);
  const Status bad_scale = w.check_spring_scale("rope", 0.0, 1.0);
  EXPECT_EQ(bad_scale.message, w.set_spring_scale("rope", 0.0, 1.0).message);
  EXPECT_NE(bad_scale.message.find("stiffness_scale: must be > 0, got 0"), std::string::npos);
  EXPECT_EQ(w.check_spring_scale("sail", 1.0, 1.0).message, "unknown body 'sail'");
  // Bounded above: a huge factor would make the substeps of one outer step explode.
  EXPECT_EQ(w.set_spring_scale("rope", 2e6, 1.0).message,
            "stiffness_scale: must be at most 1e+06 (the critical step would shrink more than "
            "1000 times), got 2e+06");
  EXPECT_NE(w.check_spring_scale("rope", 1.0, 1e7).message.find("damping_scale: must be at most"),
            std::string::npos);
  EXPECT_TRUE(w.check_spring_scale("rope", 1e6, 1e6));
  EXPECT_EQ(check_safety_factor(0.0).message, w.set_safety_factor(0.0).message);
  EXPECT_EQ(check_environment_damping(std::numeric_limits<double>::infinity()).message,
            w.set_environment_damping(std::numeric_limits<double>::infinity()).message);
  EXPECT_TRUE(w.check_spring_scale("rope", 2.0, 0.0));
  EXPECT_TRUE(check_safety_factor(1.0));
  // Bounded below: 1e-300 is in (0, 1] but asked for 2^31 - 1 substeps per outer step.
  EXPECT_EQ(w.set_safety_factor(1e-300).message,
            "safety_factor: must be at least 0.001 (the substeps would grow more than 1000 "
            "times), got 1e-300");
  EXPECT_FALSE(check_safety_factor(std::numeric_limits<double>::denorm_min()));
  EXPECT_TRUE(check_safety_factor(1e-3));
  EXPECT_TRUE(check_environment_damping(0.0));
  EXPECT_TRUE(Snapshot(w) == before);
  // Accepted values are what the getters report; reset() keeps them (tuning outlives a reset).
  ASSERT_TRUE(w.set_spring_scale("rope", 2.0, 0.5));
  ASSERT_TRUE(w.set_environment_damping(1.5));
  ASSERT_TRUE(w.set_safety_factor(0.5));
  w.reset();
  EXPECT_EQ(w.stiffness_scale(1), 2.0);
  EXPECT_EQ(w.damping_scale(1), 0.5);
  EXPECT_EQ(w.stiffness_scale(0), 1.0);
  EXPECT_EQ(w.environment_damping_per_s(), 1.5);
  EXPECT_EQ(w.safety_factor(), 0.5);
  EXPECT_NEAR(w.time_step_s(), 0.5 * w.critical_time_step_s(), 1e-15);
}

TEST(Instability, DetectedReportedAndRolledBack) {
  World w(model_from_yaml(kCloth));
  std::string warning;
  ASSERT_TRUE(w.set_time_step(3.0 * w.critical_time_step_s(), &warning));
  EXPECT_NE(warning.find("above the estimated critical time step"), std::string::npos);
  const int good = w.step_n(100000);
  EXPECT_LT(good, 1000);  // detected within a few checks, not after running on with garbage
  EXPECT_EQ(w.instability_events(), 1);
  EXPECT_TRUE(w.instability().unstable);
  EXPECT_NE(w.instability().reason.find("rolled back"), std::string::npos);
  EXPECT_TRUE(w.state().x.allFinite());
  EXPECT_TRUE(w.state().v.allFinite());
  const Diagnostics d = w.diagnostics();
  EXPECT_TRUE(std::isfinite(d.total_energy_j()));
  EXPECT_EQ(d.instability_events, 1);
  // Back to a stable step, the world runs on from the rolled-back state.
  w.set_time_step_auto();
  EXPECT_EQ(w.step_n(2000), 2000);
}

TEST(Queries, NearestNodeAndCenterOfMass) {
  World w(model_from_yaml(kCloth));
  int body = -1, node = -1;
  double distance = -1;
  ASSERT_TRUE(w.nearest_node(Eigen::Vector3d(0.31, 0.19, 1.05), &body, &node, &distance));
  EXPECT_EQ(body, 0);
  EXPECT_EQ(node, 2 * 10 + 3);
  EXPECT_NEAR(distance, std::sqrt(0.01 * 0.01 + 0.01 * 0.01 + 0.05 * 0.05), 1e-12);
  ASSERT_TRUE(w.nearest_node(Eigen::Vector3d(2, 0, 0.3), &body, &node, &distance));
  EXPECT_EQ(body, 1);
  EXPECT_EQ(node, 3);  // 0.25 m spacing from z = 1 down: node 3 at z = 0.25
  EXPECT_FALSE(w.nearest_node(Eigen::Vector3d(std::nan(""), 0, 0), &body, &node, &distance));
  const Eigen::Vector3d com = w.body_center_of_mass(0);
  EXPECT_LT((com - Eigen::Vector3d(0.45, 0.45, 1.0)).norm(), 1e-12);
  int g = -1;
  EXPECT_TRUE(w.resolve("rope", 4, &g));
  EXPECT_EQ(g, 104);
}

TEST(Substeps, OuterStepSplitsIntoStableSubsteps) {
  World w(model_from_yaml(kCloth));
  const double auto_dt = w.time_step_s();
  const int n = w.substeps_for(0.01);
  EXPECT_EQ(n, static_cast<int>(std::ceil(0.01 / auto_dt)));
  EXPECT_LE(0.01 / n, auto_dt * (1 + 1e-12));
  EXPECT_EQ(w.substeps_for(auto_dt / 10), 1);
}

TEST(Substeps, SaturateInsteadOfOverflowing) {
  // k = 1e30 N/m on 1 kg: dt_cr = 2 / sqrt(4k/m) = 1e-15 s, so a 10 s outer step would need
  // about 1e16 substeps, far past INT_MAX.
  World w(model_from_yaml(R"(
bodies: [{name: r, type: rope, nodes: 2, start: [0, 0, 1], end: [0, 0, 0], mass: 2,
          stiffness: 1.0e30}])"));
  EXPECT_LT(w.time_step_s(), 1e-14);
  EXPECT_EQ(w.substeps_for(10.0), std::numeric_limits<int>::max());
  EXPECT_EQ(w.substeps_for(w.time_step_s()), 1);
}

}  // namespace
}  // namespace mass_spring_sim
