// Obstacle contact with Coulomb friction (stages/contact.h) against the closed forms of a sled
// on an incline: it stays put below mu_static, slides with a = g (sin(theta) - mu_k cos(theta))
// above it, keeps sliding on mu_kinetic once moving; the load on the obstacle is its weight when
// it sticks and the normal force plus mu_k times it downhill when it slides; a frictionless
// scene is unchanged; bad friction is refused naming the key. Contact between bodies and of a
// body with itself (stages/body_contact.h): a sheet falling on a pinned sheet rests on it (and
// falls through without contact) and loads it with its weight, a folded body rests on itself
// only with self, the response adds no energy, bad contact settings are refused naming the key.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>

#include "mass_spring_sim/core/world.h"
#include "test_util.h"

namespace mass_spring_sim {
namespace {

using test::model_from_yaml;

constexpr double kG = 9.81;
constexpr double kNodeMass = 0.5;

// A sled: two nodes 0.1 m apart along y (level across the slope), joined by a spring, lying on
// a plane through the origin that rises with x at angle atan(slope); `v0` [m/s] downhill at
// the start. No damping of any kind.
std::string sled(double slope, const std::string& friction, double v0 = 0.0) {
  const double theta = std::atan(slope);
  const double s = std::sin(theta), c = std::cos(theta);
  char buf[1024];
  std::snprintf(buf, sizeof buf, R"(
gravity: [0, 0, -%.17g]
environment_damping: 0
obstacles:
  - {name: slope, type: plane, point: [0, 0, 0], normal: [%.17g, 0, %.17g]%s}
bodies:
  - name: sled
    type: custom
    nodes: [[0, 0, 0, %g], [0, 0.1, 0, %g]]
    springs: [[0, 1, 100, 0]]
    velocities: [[%.17g, 0, %.17g], [%.17g, 0, %.17g]])",
                kG, -s, c, friction.empty() ? "" : (", friction: " + friction).c_str(), kNodeMass,
                kNodeMass, -v0 * c, -v0 * s, -v0 * c, -v0 * s);
  return buf;
}

Eigen::Vector3d downhill(double slope) {
  const double theta = std::atan(slope);
  return -Eigen::Vector3d(std::cos(theta), 0.0, std::sin(theta));
}

// Distance node 0 has travelled downhill.
double travelled(const World& w, double slope) { return w.state().x.col(0).dot(downhill(slope)); }

TEST(Friction, ASledBelowTheStaticCoefficientStaysPut) {
  World w(model_from_yaml(sled(0.3, "0.5")));
  const int steps = static_cast<int>(std::ceil(1.0 / w.time_step_s()));
  ASSERT_EQ(w.step_n(steps), steps);
  EXPECT_LT(w.state().x.col(0).norm(), 1e-12);
  EXPECT_LT(w.state().v.col(0).norm(), 1e-12);
  // The obstacle carries the sled's whole weight: the normal force and the friction together.
  const ContactLoad load = w.contact_load(0, 0);
  EXPECT_EQ(load.nodes, 2);
  const Eigen::Vector3d weight(0.0, 0.0, -2 * kNodeMass * kG);
  EXPECT_LT((load.force - weight).norm(), 1e-9 * weight.norm()) << load.force.transpose();
  // About the plane's origin: node 1 at (0, 0.1, 0) carries half of it.
  const Eigen::Vector3d moment = Eigen::Vector3d(0.0, 0.1, 0.0).cross(0.5 * weight);
  EXPECT_LT((load.moment - moment).norm(), 1e-9) << load.moment.transpose();
}

TEST(Friction, ASledAboveItSlidesWithTheKineticDeceleration) {
  const double slope = 0.5, mu = 0.2;
  const double theta = std::atan(slope);
  World w(model_from_yaml(sled(slope, "0.2")));
  const double dt = w.time_step_s();
  const int n = static_cast<int>(std::ceil(0.5 / dt));
  ASSERT_EQ(w.step_n(n), n);
  // s = a t^2 / 2, to the scheme's start (the first step moves by dt^2 a, not dt^2 a / 2: 1/n).
  const double a = kG * (std::sin(theta) - mu * std::cos(theta));
  const double t = n * dt;
  const double expected = 0.5 * a * t * t;
  EXPECT_NEAR(travelled(w, slope), expected, 2.0 / n * expected);
  EXPECT_EQ(w.state().x.col(1).dot(downhill(slope)), travelled(w, slope));
  // The obstacle: minus the normal force, and mu_k times it dragged downhill.
  const double normal = 2 * kNodeMass * kG * std::cos(theta);
  const Eigen::Vector3d plane_n(-std::sin(theta), 0.0, std::cos(theta));
  const Eigen::Vector3d force = -normal * plane_n + mu * normal * downhill(slope);
  const ContactLoad load = w.contact_load(0, 0);
  EXPECT_LT((load.force - force).norm(), 1e-9 * force.norm()) << load.force.transpose();
  // Frictionless, it goes 1 / (1 - mu / slope) = 1.67 times as far: to rounding, since the
  // scheme takes a constant acceleration the same way with friction and without.
  World free(model_from_yaml(sled(slope, "")));
  ASSERT_EQ(free.step_n(n), n);
  EXPECT_NEAR(travelled(w, slope) / travelled(free, slope), 1.0 - mu / slope, 1e-9);
}

TEST(Friction, StaticHoldsARestingSledKineticActsOnAMovingOne) {
  // tan(theta) = 0.5 lies between mu_kinetic = 0.2 and mu_static = 0.6.
  const double slope = 0.5, theta = std::atan(slope);
  const std::string friction = "{static: 0.6, kinetic: 0.2}";
  World resting(model_from_yaml(sled(slope, friction)));
  const int n = static_cast<int>(std::ceil(0.5 / resting.time_step_s()));
  ASSERT_EQ(resting.step_n(n), n);
  EXPECT_LT(resting.state().x.col(0).norm(), 1e-12);
  // Pushed downhill at 0.5 m/s it slides on kinetic friction: s = v0 t + a t^2 / 2.
  World moving(model_from_yaml(sled(slope, friction, 0.5)));
  const double dt = moving.time_step_s();
  ASSERT_EQ(moving.step_n(n), n);
  const double t = n * dt;
  const double a = kG * (std::sin(theta) - 0.2 * std::cos(theta));
  EXPECT_NEAR(travelled(moving, slope), 0.5 * t + 0.5 * a * t * t, 2.0 / n * (0.5 * t));
}

TEST(Friction, AFrictionlessSceneHasNoFrictionAndItsFingerprint) {
  const Model plain = model_from_yaml(sled(0.5, ""));
  const Model zero = model_from_yaml(sled(0.5, "0"));
  const Model some = model_from_yaml(sled(0.5, "0.2"));
  EXPECT_EQ(plain.obstacles[0].friction_static, 0.0);
  EXPECT_EQ(some.obstacles[0].friction_static, 0.2);
  EXPECT_EQ(some.obstacles[0].friction_kinetic, 0.2);
  EXPECT_EQ(model_fingerprint(plain), model_fingerprint(zero));
  EXPECT_NE(model_fingerprint(plain), model_fingerprint(some));
}

// Five nodes 0.1 m apart along x at height z over a level table, the last one pinned.
std::string rope_over_table(double z) {
  char buf[512];
  std::snprintf(buf, sizeof buf, R"(
obstacles:
  - {name: table, type: plane, point: [0, 0, 0], normal: [0, 0, 1]}
bodies:
  - {name: r, type: rope, nodes: 5, start: [0, 0, %g], end: [0.4, 0, %g], node_mass: 0.1,
     stiffness: 100, pinned: [4]})",
                z, z);
  return buf;
}

TEST(Contact, TheNodesInContactAreListedOnce) {
  // 1 cm below the table: a step pushes the four free nodes out onto it (the pinned one is
  // prescribed), listed in order, each once; 0.5 m above it, none.
  World below(model_from_yaml(rope_over_table(-0.01)));
  EXPECT_TRUE(below.contact_nodes().empty());  // before the first step
  ASSERT_TRUE(below.step());
  EXPECT_EQ(below.contact_nodes(), (std::vector<int>{0, 1, 2, 3}));
  for (int n : below.contact_nodes()) EXPECT_NEAR(below.state().x(2, n), 0.0, 1e-12) << n;
  ASSERT_TRUE(below.step());
  EXPECT_EQ(below.contact_nodes(), (std::vector<int>{0, 1, 2, 3}));  // resting: still pressed
  World above(model_from_yaml(rope_over_table(0.5)));
  ASSERT_TRUE(above.step());
  EXPECT_TRUE(above.contact_nodes().empty());
  World none(
      model_from_yaml(rope_over_table(-0.01).substr(rope_over_table(-0.01).find("bodies:"))));
  ASSERT_TRUE(none.step());
  EXPECT_TRUE(none.contact_nodes().empty());  // no obstacle, no contact stage
}

TEST(Friction, BadFrictionIsRefusedNamingTheKey) {
  const auto error = [](const std::string& friction) {
    return test::scene_error(sled(0.5, friction));
  };
  EXPECT_NE(error("-0.1").find("obstacles[0].friction.static: must be in [0, 10], got -0.1"),
            std::string::npos)
      << error("-0.1");
  EXPECT_NE(error("{static: 0.2, kinetic: 0.5}")
                .find("obstacles[0].friction.kinetic: must be at most friction.static (0.2), "
                      "got 0.5"),
            std::string::npos)
      << error("{static: 0.2, kinetic: 0.5}");
  EXPECT_NE(error("11").find("obstacles[0].friction.static: must be in [0, 10], got 11"),
            std::string::npos);
  EXPECT_NE(error(".nan").find("friction.static"), std::string::npos) << error(".nan");
  EXPECT_NE(error("{kinetic: 0.1}").find("obstacles[0].friction.static: missing"),
            std::string::npos)
      << error("{kinetic: 0.1}");
  EXPECT_NE(error("{static: 0.1, wet: 1}").find("wet"), std::string::npos)
      << error("{static: 0.1, wet: 1}");
  EXPECT_NE(error("[0.1]").find("obstacles[0].friction"), std::string::npos) << error("[0.1]");
}

// --- contact between bodies and of a body with itself (stages/body_contact.h) ---------------

namespace body_contact {

// A pinned sheet at z = 0.5 and, 5 cm above its middle, a small free one that falls on it.
std::string two_cloths(const std::string& contact, double damping = 1.0) {
  return "environment_damping: " + std::to_string(damping) + "\n" + contact + R"(
bodies:
  - {name: floor, type: cloth, rows: 9, cols: 9, size: [0.4, 0.4], origin: [0, 0, 0.5],
     mass: 0.2, stiffness: 500, pinned: [0, 8, 72, 80]}
  - {name: sheet, type: cloth, rows: 5, cols: 5, size: [0.2, 0.2], origin: [0.1, 0.1, 0.55],
     mass: 0.05, stiffness: 200})";
}

// One body folded over itself: a bottom sheet of 5 x 5 nodes 5 cm apart (0..24, corners pinned)
// and, 3 cm above its middle, a top sheet of 3 x 3 (25..33), hung from the bottom by springs at
// its x = 0.05 edge.
std::string folded(const std::string& contact) {
  std::string nodes, springs, triangles;
  const auto add_sheet = [&](int first, int n, double offset, double z) {
    for (int i = 0; i < n; ++i) {
      for (int j = 0; j < n; ++j) {
        nodes += (nodes.empty() ? "[" : ", [") + std::to_string(offset + 0.05 * i) + ", " +
                 std::to_string(offset + 0.05 * j) + ", " + std::to_string(z) + ", 0.002]";
        const std::string k = std::to_string(first + i * n + j);
        const std::string right = std::to_string(first + i * n + j + 1);
        const std::string up = std::to_string(first + (i + 1) * n + j);
        const std::string diagonal = std::to_string(first + (i + 1) * n + j + 1);
        if (j + 1 < n) springs += ", [" + k + ", " + right + ", 50, 0]";
        if (i + 1 < n) springs += ", [" + k + ", " + up + ", 50, 0]";
        if (i + 1 < n && j + 1 < n) {
          triangles += ", [" + k + ", " + up + ", " + diagonal + "], [" + k + ", " + diagonal +
                       ", " + right + "]";
        }
      }
    }
  };
  add_sheet(0, 5, 0.0, 0.5);
  add_sheet(25, 3, 0.05, 0.53);
  for (int j = 0; j < 3; ++j)  // the fold: top (0, j) hangs from bottom (1, j + 1)
    springs += ", [" + std::to_string(25 + j) + ", " + std::to_string(5 + j + 1) + ", 50, 0]";
  return "environment_damping: 1\n" + contact +
         "\nbodies:\n  - {name: fold, type: custom, nodes: [" + nodes + "], springs: [" +
         springs.substr(2) + "], triangles: [" + triangles.substr(2) + "], pinned: [0, 4, 20, 24]}";
}

double min_z(const World& w, int first, int count) {
  return w.state().x.row(2).segment(first, count).minCoeff();
}

World run(const std::string& scene, double seconds) {
  World w(model_from_yaml(scene));
  const int n = static_cast<int>(std::ceil(seconds / w.time_step_s()));
  EXPECT_EQ(w.step_n(n), n);
  return w;
}

TEST(BodyContact, ASheetFallingOnAnotherRestsOnItWithoutContactItFallsThrough) {
  const World on = run(two_cloths("contact: {self: true, bodies: true, thickness: 0.005}"), 3.0);
  const double floor_lowest = min_z(on, 0, 81);
  EXPECT_GT(floor_lowest, 0.3);  // the floor sags under the sheet, pinned at its corners
  // Every node of the sheet lies above the floor's lowest node, kept off its triangles.
  EXPECT_GT(min_z(on, 81, 25), floor_lowest) << min_z(on, 81, 25);
  EXPECT_LT(on.diagnostics().kinetic_energy_j, 1e-3);  // it came to rest on the floor
  // Resting, it is held off the floor every step: both bodies' nodes are in contact.
  const std::vector<int>& touching = on.contact_nodes();
  ASSERT_FALSE(touching.empty());
  EXPECT_LT(touching.front(), 81);  // a floor corner of a pair
  EXPECT_GE(touching.back(), 81);   // a sheet node
  EXPECT_LT(touching.back(), 106);
  const World off = run(two_cloths(""), 1.0);
  EXPECT_LT(min_z(off, 81, 25), -3.0);  // without contact: free fall through the floor
}

// Resting on the floor, the sheet loads it with its weight and the floor holds it up with as
// much (World::body_load; what ~reaction/sheet/floor publishes): the mean over the last 0.5 s,
// to 1 %. Not each step's: the pairs are resolved one after the other, and a step's load is off
// its weight by up to 25 % (0.12 N of 0.49 N measured), as the obstacles' surface contact was
// before its contacts were solved together (docs/performance.md, "Surface contact at rest").
TEST(BodyContact, TheSheetLoadsTheFloorWithItsWeight) {
  World w(model_from_yaml(two_cloths("contact: {bodies: true, thickness: 0.005}", 5.0)));
  const double dt = w.time_step_s();
  const int settle = static_cast<int>(std::ceil(3.5 / dt)), last = static_cast<int>(0.5 / dt);
  ASSERT_EQ(w.step_n(settle), settle);
  const Eigen::Vector3d weight(0.0, 0.0, -0.05 * kG);
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (int k = 0; k < last; ++k) {
    ASSERT_TRUE(w.step());
    const ContactLoad on_floor = w.body_load(1, 0), on_sheet = w.body_load(0, 1);
    mean += on_floor.force / last;
    EXPECT_GT(on_floor.nodes, 0);
    EXPECT_EQ(on_sheet.nodes, on_floor.nodes);
    // What the floor puts on the sheet is minus that, to the floor's pinned corners: a pair's
    // response moves only free nodes, so when a corner is in it the sheet's share differs.
    EXPECT_LT((on_sheet.force + on_floor.force).norm(), 0.01 * weight.norm())
        << on_sheet.force.transpose() << " / " << on_floor.force.transpose();
  }
  EXPECT_LT((mean - weight).norm(), 0.01 * weight.norm()) << mean.transpose();
  // A body and itself, and a body that is not there: nothing.
  EXPECT_EQ(w.body_load(0, 0).nodes, 0);
  EXPECT_EQ(w.body_load(0, 0).force.norm(), 0.0);
  EXPECT_EQ(w.body_load(2, 0).force.norm(), 0.0);
  EXPECT_EQ(w.body_load(-1, 0).nodes, 0);
  // Without body contact the sheet falls through the floor, loading nothing.
  World off(model_from_yaml(two_cloths("", 5.0)));
  ASSERT_EQ(off.step_n(100), 100);
  EXPECT_EQ(off.body_load(1, 0).force.norm(), 0.0);
}

TEST(BodyContact, AFoldedSheetRestsOnItselfOnlyWithSelf) {
  const World self = run(folded("contact: {self: true, thickness: 0.005}"), 1.0);
  EXPECT_GT(min_z(self, 25, 9), min_z(self, 0, 25)) << min_z(self, 25, 9);
  const World bodies = run(folded("contact: {bodies: true, thickness: 0.005}"), 1.0);
  EXPECT_LT(min_z(bodies, 25, 9), min_z(bodies, 0, 25));  // one body: it passes through
}

// The most the total energy rises above its start over 3 s, undamped, and where it ends.
std::pair<double, double> energy_rise(const std::string& scene) {
  World w(model_from_yaml(scene));
  const double e0 = w.diagnostics().total_energy_j();
  double highest = e0;
  const int n = static_cast<int>(std::ceil(3.0 / w.time_step_s()));
  for (int k = 0; k < n; k += 10) {
    EXPECT_EQ(w.step_n(10), 10);
    highest = std::max(highest, w.diagnostics().total_energy_j());
  }
  return {highest - e0, w.diagnostics().total_energy_j() - e0};
}

TEST(BodyContact, TheResponseAddsNoEnergy) {
  // Undamped, the energy rises above its start no more than the scheme's own fluctuation (the
  // same scene without contact, the sheet falling past the vibrating floor), and the contact,
  // inelastic, ends far below it.
  const auto [rise, end] =
      energy_rise(two_cloths("contact: {self: true, bodies: true, thickness: 0.005}", 0.0));
  const auto [free_rise, free_end] = energy_rise(two_cloths("", 0.0));
  EXPECT_LE(rise, free_rise);
  EXPECT_LT(end, -0.01);  // J: the drop of the sheet onto the floor is 0.025 J
}

TEST(BodyContact, TheShippedDrapeSettlesOnTheBallAndTheTable) {
  // config/drape.yaml: a cloth dropped on a ball on a table, with friction and self-contact.
  World w(build_model(load_scene_file(test::source_path("config/drape.yaml"))));
  const int n = static_cast<int>(std::ceil(2.0 / w.time_step_s()));
  ASSERT_EQ(w.step_n(n), n);
  EXPECT_EQ(w.instability_events(), 0);
  const Eigen::Vector3d centre(0.5, 0.5, 0.15);
  for (int k = 0; k < w.model().node_count(); ++k) {
    EXPECT_GE(w.state().x(2, k), -1e-12) << k;                          // above the table
    EXPECT_GE((w.state().x.col(k) - centre).norm(), 0.15 - 1e-9) << k;  // outside the ball
  }
  // Both carry it: the sum of their loads is about the cloth's weight once it has landed.
  const double weight = 0.15 * 9.81;
  const double carried = -(w.contact_load(0, 0).force.z() + w.contact_load(0, 1).force.z());
  EXPECT_GT(w.contact_load(0, 1).nodes, 0);
  EXPECT_NEAR(carried, weight, 0.2 * weight);
}

TEST(BodyContact, BadContactIsRefusedNamingTheKey) {
  const auto error = [](const std::string& contact) {
    return test::scene_error(two_cloths(contact));
  };
  EXPECT_NE(error("contact: {bodies: true, thickness: 0}")
                .find("contact.thickness: must be > 0 m and finite, got 0"),
            std::string::npos);
  EXPECT_NE(error("contact: {bodies: true, thickness: 0.03}")
                .find("contact.thickness: must be at most half the smallest rest length (0.025 m),"
                      " got 0.03 m"),
            std::string::npos)
      << error("contact: {bodies: true, thickness: 0.03}");
  EXPECT_NE(error("contact: {bodies: true, thickness: 0.005, friction: -1}")
                .find("contact.friction.static: must be in [0, 10], got -1"),
            std::string::npos);
  EXPECT_NE(error("contact: {bodies: true}").find("contact.thickness: missing"), std::string::npos);
  EXPECT_NE(error("contact: {bodies: true, thickness: 0.005, sticky: 1}").find("sticky"),
            std::string::npos);
}

}  // namespace body_contact

}  // namespace
}  // namespace mass_spring_sim
