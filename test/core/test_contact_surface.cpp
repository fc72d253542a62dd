// Obstacles against the bodies' triangles (scene key surface, stages/contact.h): a capsule and a
// sphere thinner than the node spacing, lowered between the nodes of a pinned cloth, are stopped
// by its surface (no triangle crosses the tool's axis or its underside; the cloth deflects; the
// pins' load changes by exactly what the tool carries) and pass through without the key; a thin
// capsule holding a free cloth up carries its weight; bad input is refused naming the key.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "mass_spring_sim/core/world.h"
#include "test_util.h"

namespace mass_spring_sim {
namespace {

using Eigen::Vector3d;
using test::model_from_yaml;

constexpr double kG = 9.81;
constexpr double kRadius = 0.001;  // m: a tenth of the cloth's node spacing

// Whether segment [p, q] passes through triangle (a, b, c): the test's own oracle, by the signed
// volumes (the ends on either side of the plane, and the line inside the triangle's three edges).
bool crosses(const Vector3d& p, const Vector3d& q, const Vector3d& a, const Vector3d& b,
             const Vector3d& c) {
  const auto volume = [](const Vector3d& u, const Vector3d& v, const Vector3d& w,
                         const Vector3d& z) { return (v - u).cross(w - u).dot(z - u); };
  const double sp = volume(a, b, c, p), sq = volume(a, b, c, q);
  if (sp * sq > 0.0) return false;
  const double e0 = volume(p, q, a, b), e1 = volume(p, q, b, c), e2 = volume(p, q, c, a);
  return (e0 >= 0.0 && e1 >= 0.0 && e2 >= 0.0) || (e0 <= 0.0 && e1 <= 0.0 && e2 <= 0.0);
}

// How many triangles of `w` segment [p, q] passes through.
int crossed(const World& w, const Vector3d& p, const Vector3d& q) {
  int n = 0;
  for (const auto& t : w.model().triangles) {
    n += crosses(p, q, w.state().x.col(t[0]), w.state().x.col(t[1]), w.state().x.col(t[2]));
  }
  return n;
}

// A drum: a cloth of 11 x 11 nodes 1 cm apart at z = 0.5, its border pinned, and a tool of
// radius 1 mm 1 cm above its middle, between the nodes: a capsule along x at y = 5.5 cm from
// x = 3.5 to 6.5 cm, or a sphere at (5.5, 5.5) cm.
std::string drum(const std::string& tool, const std::string& surface) {
  std::string pinned;
  for (int k = 0; k < 11; ++k) {
    pinned += std::to_string(k) + ", " + std::to_string(110 + k) + ", ";
    if (k > 0 && k < 10)
      pinned += std::to_string(11 * k) + ", " + std::to_string(11 * k + 10) + ", ";
  }
  const std::string shape =
      tool == "capsule" ? "type: capsule, a: [0.035, 0.055, 0.505], b: [0.065, 0.055, 0.505]"
                        : "type: sphere, center: [0.055, 0.055, 0.505]";
  return "environment_damping: 5\nobstacles:\n  - {name: tool, " + shape + ", radius: 0.001" +
         surface + R"(}
bodies:
  - {name: cloth, type: cloth, rows: 11, cols: 11, size: [0.1, 0.1], origin: [0, 0, 0.5],
     mass: 0.1, stiffness: 500, damping: 0.01, shear: {stiffness: 200}, pinned: [)" +
         pinned.substr(0, pinned.size() - 2) + "]}";
}

std::vector<int> border() {
  std::vector<int> nodes;
  for (int k = 0; k < 121; ++k) {
    if (k < 11 || k >= 110 || k % 11 == 0 || k % 11 == 10) nodes.push_back(k);
  }
  return nodes;
}

Vector3d pin_load(const World& w) {
  Vector3d force;
  EXPECT_TRUE(w.group_load("cloth", border(), &force, nullptr, nullptr).ok);
  return force;
}

// The lowest of the four nodes around the tool [m].
double middle_z(const World& w) {
  return std::min({w.state().x(2, 60), w.state().x(2, 61), w.state().x(2, 71), w.state().x(2, 72)});
}

struct Pressed {
  int steps_crossed = 0;  // steps after which a triangle crossed the tool's axis or underside
  double rest_z = 0.0, middle_z = 0.0;  // middle_z() at rest, and pressed [m]
  Vector3d load = Vector3d::Zero(), pin_change = Vector3d::Zero();
  int triangles = 0;
  // Over the last second held: the largest kinetic energy (of the reported velocities) [J] and
  // move of a node in one step [m], the steps whose count of triangles in contact differed from
  // the step before, and the largest |load - last load| [N].
  double kinetic_j = 0.0, move_m = 0.0, load_spread_n = 0.0;
  int count_changes = 0;
};

double kinetic_energy(const World& w) {
  double e = 0.0;
  for (int n = 0; n < w.model().node_count(); ++n)
    e += 0.5 * w.model().mass[n] * w.state().v.col(n).squaredNorm();
  return e;
}

// The last second of a press: what Pressed keeps of it.
void watch(const World& w, const Matrix3Xd& before, int triangles_before, Pressed* out) {
  out->kinetic_j = std::max(out->kinetic_j, kinetic_energy(w));
  for (int n = 0; n < w.model().node_count(); ++n)
    out->move_m = std::max(out->move_m, (w.state().x.col(n) - before.col(n)).norm());
  out->count_changes += w.contact_load(0, 0).triangles != triangles_before;
}

// The drum left to settle under its weight for 2 s (its middle sags 7 mm), then the tool lowered
// 2.2 cm at 2 cm/s (1.7 cm below the drum's plane, 1 cm below its sagging middle) and held for
// `hold_s`. `pin_change`: the pins' load then minus that of the drum at rest before the tool
// touched it.
Pressed press(const std::string& tool, const std::string& surface, double hold_s = 2.0) {
  World w(model_from_yaml(drum(tool, surface)));
  const double dt = w.time_step_s();
  const int settle = static_cast<int>(std::ceil(2.0 / dt));
  EXPECT_EQ(w.step_n(settle), settle);
  const Vector3d resting = pin_load(w);
  Pressed out;
  out.rest_z = middle_z(w);
  const int lower = static_cast<int>(std::ceil(1.1 / dt));
  const int hold = static_cast<int>(std::ceil(hold_s / dt)), last = static_cast<int>(1.0 / dt);
  Vector3d last_load = Vector3d::Zero();
  for (int n = 0; n < lower + hold; ++n) {
    const double z = -0.02 * std::min(n + 1, lower) * dt;
    EXPECT_TRUE(w.set_obstacle_pose("tool", Eigen::Isometry3d(Eigen::Translation3d(0, 0, z))).ok);
    const Matrix3Xd before = w.state().x;
    const int triangles_before = w.contact_load(0, 0).triangles;
    EXPECT_TRUE(w.step());
    if (n >= lower + hold - last) {
      watch(w, before, triangles_before, &out);
      out.load_spread_n =
          std::max(out.load_spread_n, (w.contact_load(0, 0).force - last_load).norm());
    }
    last_load = w.contact_load(0, 0).force;
    // The capsule's axis and, 0.99 of the radius below it, its underside; the sphere's vertical
    // diameter, to 0.99 of the radius.
    const Vector3d below(0.0, 0.0, -0.99 * kRadius);
    const Vector3d c(0.055, 0.055, 0.505 + z);
    const Vector3d p = tool == "capsule" ? Vector3d(0.035, 0.055, 0.505 + z) : Vector3d(c - below);
    const Vector3d q = tool == "capsule" ? Vector3d(0.065, 0.055, 0.505 + z) : Vector3d(c + below);
    const Vector3d down = tool == "capsule" ? below : Vector3d::Zero();
    if (crossed(w, p, q) + crossed(w, p + down, q + down) > 0) ++out.steps_crossed;
    if (n == lower + hold - 1) {
      out.load = w.contact_load(0, 0).force;
      out.pin_change = pin_load(w) - resting;
    }
  }
  out.middle_z = middle_z(w);
  out.triangles = w.contact_load(0, 0).triangles;
  EXPECT_EQ(w.contact_load(0, 0).nodes, 0);  // every node stays clear of a tool this thin
  return out;
}

TEST(ContactSurface, AThinCapsuleBetweenTheNodesIsStoppedByTheSurface) {
  const Pressed on = press("capsule", ", surface: true");
  EXPECT_EQ(on.steps_crossed, 0);
  // The tool's underside ends 1 cm below where the sagging drum's middle rested: the cloth
  // around it went down with it.
  EXPECT_LT(on.middle_z, on.rest_z - 0.006) << on.middle_z << " from " << on.rest_z;
  EXPECT_GT(on.triangles, 0);
  EXPECT_GT(on.load.z(), 0.05) << on.load.transpose();  // N: the drum pushes the tool up
  // At rest the pins take off the body what the tool puts on it: their load changes by minus
  // the tool's (the cloth's springs and weight balance both), to 1 %.
  EXPECT_LT((on.pin_change + on.load).norm(), 0.01 * on.load.norm())
      << on.pin_change.transpose() << " / " << on.load.transpose();
  // Without the key the nodes alone are tested: the tool passes between them, carrying nothing.
  const Pressed off = press("capsule", "");
  EXPECT_GT(off.steps_crossed, 0);
  EXPECT_NEAR(off.middle_z, off.rest_z, 1e-4);
  EXPECT_EQ(off.load.norm(), 0.0);
  EXPECT_EQ(off.triangles, 0);
  // Declared false, it is the scene without the key, to the bit.
  World plain(model_from_yaml(drum("capsule", "")));
  World declared(model_from_yaml(drum("capsule", ", surface: false")));
  EXPECT_EQ(model_fingerprint(plain.model()), model_fingerprint(declared.model()));
  EXPECT_NE(model_fingerprint(plain.model()),
            model_fingerprint(model_from_yaml(drum("capsule", ", surface: true"))));
  ASSERT_EQ(plain.step_n(100), 100);
  ASSERT_EQ(declared.step_n(100), 100);
  EXPECT_EQ(plain.state_hash(), declared.state_hash());
}

TEST(ContactSurface, AThinSphereBetweenTheNodesIsStoppedByTheSurface) {
  const Pressed on = press("sphere", ", surface: true");
  EXPECT_EQ(on.steps_crossed, 0);
  EXPECT_LT(on.middle_z, on.rest_z - 0.006) << on.middle_z << " from " << on.rest_z;
  EXPECT_LT((on.pin_change + on.load).norm(), 0.01 * on.load.norm())
      << on.pin_change.transpose() << " / " << on.load.transpose();
  const Pressed off = press("sphere", "");
  EXPECT_GT(off.steps_crossed, 0);
  EXPECT_EQ(off.load.norm(), 0.0);
}

// Held for 8 s after the press, the drum comes to rest under either tool. Over the last second
// no node moves more than 1e-8 m in a step, the kinetic energy of the reported velocities stays
// below 1e-9 J (the drum holds about 0.02 J of elastic energy), the count of triangles in contact
// does not change, and the load changes by less than 1e-4 of itself from one step to the next.
// Before the contacts of a step were solved together, on the planes where the triangles were one
// step back (stages/contact.cpp), the capsule's end contacts switched on and off every step and
// the drum's kinetic energy grew, to 4e-3 J by then; the sphere's to 3e-3 J.
TEST(ContactSurface, APressedDrumComesToRestUnderAThinTool) {
  for (const char* tool : {"capsule", "sphere"}) {
    const Pressed on = press(tool, ", surface: true", 8.0);
    EXPECT_LT(on.move_m, 1e-8) << tool;
    EXPECT_LT(on.kinetic_j, 1e-9) << tool;
    EXPECT_EQ(on.count_changes, 0) << tool;
    EXPECT_LT(on.load_spread_n, 1e-4 * on.load.norm()) << tool << ": " << on.load.transpose();
    EXPECT_LT((on.pin_change + on.load).norm(), 0.01 * on.load.norm()) << tool;
  }
}

// A free cloth of 5 x 6 nodes 1 cm apart (0.01 kg) dropped from 0.5 mm onto a capsule of radius
// 1 mm along x, 8 cm long, whose axis lies between its middle rows: it folds over the capsule
// and hangs on it, held by friction.
std::string towel(const std::string& surface) {
  return R"(environment_damping: 3
obstacles:
  - {name: rod, type: capsule, a: [-0.02, 0.025, 0.5], b: [0.06, 0.025, 0.5], radius: 0.001,
     friction: 1.0)" +
         surface + R"(}
bodies:
  - {name: towel, type: cloth, rows: 6, cols: 5, size: [0.04, 0.05], origin: [0, 0, 0.5015],
     mass: 0.01, stiffness: 50, damping: 0.002, shear: {stiffness: 20}})";
}

TEST(ContactSurface, AThinCapsuleHoldingAClothUpCarriesItsWeight) {
  World w(model_from_yaml(towel(", surface: true")));
  const int n = static_cast<int>(std::ceil(4.0 / w.time_step_s()));
  const int last = static_cast<int>(0.5 / w.time_step_s());
  ASSERT_EQ(w.step_n(n - last), n - last);
  double lowest = 0.0, highest = -1.0;  // the rod's vertical load over the last 0.5 s [N]
  for (int k = 0; k < last; ++k) {
    ASSERT_TRUE(w.step());
    const double z = w.contact_load(0, 0).force.z();
    lowest = k == 0 ? z : std::min(lowest, z);
    highest = k == 0 ? z : std::max(highest, z);
  }
  // It hangs on the rod, draped over it: no node more than a radius above its top (the two rows
  // beside it are 5 mm off its axis, on the triangles that touch it), none fallen away.
  EXPECT_LT(w.state().x.row(2).maxCoeff(), 0.5 + 2.0 * kRadius);
  EXPECT_GT(w.state().x.row(2).minCoeff(), 0.5 - 0.03);
  // At rest the rod carries the whole weight (the only other force on the cloth), to 1 %.
  const Vector3d weight(0.0, 0.0, -0.01 * kG);
  const ContactLoad load = w.contact_load(0, 0);
  EXPECT_EQ(load.nodes, 0);
  EXPECT_GT(load.triangles, 0);
  EXPECT_LT((load.force - weight).norm(), 0.01 * weight.norm()) << load.force.transpose();
  // And in every step: it changes by less than 1 % of the weight over the last 0.5 s (with the
  // contacts resolved one after the other it ranged over 12 %, the line contact along the rod
  // held at one end of the line and then at the other).
  EXPECT_LT(highest - lowest, 0.01 * weight.norm()) << lowest << " .. " << highest;
  // Without the key it falls past the rod between the nodes.
  World off(model_from_yaml(towel("")));
  ASSERT_EQ(off.step_n(n), n);
  EXPECT_LT(off.state().x.row(2).maxCoeff(), 0.0);
  EXPECT_EQ(off.contact_load(0, 0).force.norm(), 0.0);
}

TEST(ContactSurface, BadSurfaceIsRefusedNamingTheKeyAndTheValue) {
  EXPECT_NE(test::scene_error(drum("capsule", ", surface: maybe"))
                .find("obstacles[0].surface: expected true or false, got 'maybe'"),
            std::string::npos)
      << test::scene_error(drum("capsule", ", surface: maybe"));
  EXPECT_NE(test::scene_error(drum("sphere", ", surface: [true]"))
                .find("obstacles[0].surface: expected true or false, got a list"),
            std::string::npos);
  // A plane meets a triangle first at a corner, which the node test stops: the key is refused.
  const std::string plane = test::scene_error(
      "obstacles: [{name: table, type: plane, point: [0, 0, 0], normal: [0, 0, 1], surface: "
      "true}]\nbodies: [{name: r, type: rope, nodes: 3, node_mass: 1, stiffness: 1}]");
  EXPECT_NE(plane.find("obstacles[0].surface: a plane meets a triangle first at a corner node"),
            std::string::npos)
      << plane;
  EXPECT_NE(plane.find("got true"), std::string::npos) << plane;
  EXPECT_EQ(test::scene_error(drum("capsule", ", surface: true")), "");
}

}  // namespace
}  // namespace mass_spring_sim
