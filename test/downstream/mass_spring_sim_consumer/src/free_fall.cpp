// What a package that builds on mass_spring_sim does with the core, through its installed
// headers only (include/mass_spring_sim/core/): a scene built in code (a thrown cloth and a
// rope, nothing pinned), stepped, and checked against what is known exactly:
// - the model's sizes: nodes, springs and triangles of each builder, counted by hand;
// - each body's centre of mass follows x0 + v0 t + g t^2 / 2 and its velocity v0 + g t (springs
//   act in equal and opposite pairs, and central differences are exact for motion quadratic in
//   t, as test/core/test_physics.cpp's FreeCube checks inside the package);
// - the same bits (World::state_hash) on one thread and on two, and at every instruction-set
//   level this CPU has (isa.h).
// Prints one line per check and exits 1 naming what failed.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <exception>
#include <string>
#include <vector>

#include "mass_spring_sim/core/isa.h"
#include "mass_spring_sim/core/scene.h"
#include "mass_spring_sim/core/world.h"

namespace mss = mass_spring_sim;

namespace {

int checks = 0;
int failures = 0;

void check(bool ok, const std::string& what) {
  ++checks;
  if (!ok) ++failures;
  std::printf("%s %s\n", ok ? "ok  " : "FAIL", what.c_str());
  std::fflush(stdout);  // what was checked is kept if a later check crashes
}

std::string num(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%.3g", v);
  return text;
}

std::string hex(std::uint64_t v) {
  char text[24];
  std::snprintf(text, sizeof text, "%016llx", static_cast<unsigned long long>(v));
  return text;
}

const Eigen::Vector3d kGravity(0.0, 0.0, -9.81);

// A 6 x 5 cloth of 0.4 m x 0.5 m with shear springs, thrown upwards.
mss::BodySpec sheet() {
  mss::BodySpec b;
  b.name = "sheet";
  b.type = mss::BodyType::kCloth;
  b.rows = 6;
  b.cols = 5;
  b.cloth_size_m = mss::Vector2dUnaligned(0.4, 0.5);
  b.origin_m = Eigen::Vector3d(0.0, 0.0, 2.0);
  b.mass_kg = 0.3;
  b.edges = mss::SpringParams{true, 400.0, 0.02, 0.0};
  b.shear = mss::SpringParams{true, 100.0, 0.01, 0.0};
  b.initial_velocity_m_per_s = Eigen::Vector3d(0.4, -0.2, 2.0);
  return b;
}

// A rope of 8 nodes with bend springs, thrown sideways.
mss::BodySpec rope() {
  mss::BodySpec b;
  b.name = "rope";
  b.type = mss::BodyType::kRope;
  b.rope_nodes = 8;
  b.start_m = Eigen::Vector3d(1.0, 0.0, 2.0);
  b.end_m = Eigen::Vector3d(1.7, 0.0, 2.0);
  b.node_mass_kg = 0.01;
  b.edges = mss::SpringParams{true, 300.0, 0.01, 0.0};
  b.bend = mss::SpringParams{true, 20.0, 0.0, 0.0};
  b.initial_velocity_m_per_s = Eigen::Vector3d(-0.3, 0.5, 1.0);
  return b;
}

mss::Scene scene(bool with_rope) {
  mss::Scene s;
  s.source = "free_fall.cpp";
  s.settings.gravity_m_per_s2 = kGravity;
  s.settings.environment_damping_per_s = 0.0;  // C = c M would slow the centre of mass
  s.bodies.push_back(sheet());
  if (with_rope) s.bodies.push_back(rope());
  return s;
}

void check_sizes(const mss::Model& m) {
  // Cloth r x c: r (c - 1) + c (r - 1) edges, 2 (r - 1)(c - 1) shear springs and as many
  // triangles; rope of n: n - 1 edges and n - 2 bend springs.
  const int cloth_springs = 6 * 4 + 5 * 5 + 2 * 5 * 4;
  check(m.bodies.size() == 2 && m.node_count() == 30 + 8,
        "2 bodies, 38 nodes (got " + std::to_string(m.bodies.size()) + ", " +
            std::to_string(m.node_count()) + ")");
  check(m.spring_count() == cloth_springs + 7 + 6,
        "102 springs (got " + std::to_string(m.spring_count()) + ")");
  check(m.triangles.size() == 40, "40 triangles (got " + std::to_string(m.triangles.size()) + ")");
  if (m.bodies.size() != 2) return;
  const mss::Body& r = m.bodies[1];
  check(r.name == "rope" && r.first_node == 30 && r.node_count == 8 &&
            r.first_spring == cloth_springs && r.spring_count == 13,
        "the rope is nodes 30..37 and springs 89..101 (got " + r.name + " at node " +
            std::to_string(r.first_node) + ", spring " + std::to_string(r.first_spring) + ")");
}

Eigen::Vector3d body_velocity(const mss::World& w, int b) {
  const mss::Body& body = w.model().bodies[b];
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  double mass = 0.0;
  for (int i = body.first_node; i < body.first_node + body.node_count; ++i) {
    p += w.model().mass[i] * w.state().v.col(i);
    mass += w.model().mass[i];
  }
  return p / mass;
}

// Every body of `w` after `steps` steps against the ballistic path, to `tol` [m, m/s].
void check_ballistic(mss::World& w, int steps, double tol) {
  const mss::Model& m = w.model();
  std::vector<Eigen::Vector3d> x0, v0;
  for (int b = 0; b < static_cast<int>(m.bodies.size()); ++b) {
    x0.push_back(w.body_center_of_mass(b));
    v0.push_back(body_velocity(w, b));
  }
  const std::string path = w.step_path();
  const int taken = w.step_n(steps);
  check(taken == steps, "stepped " + std::to_string(taken) + " of " + std::to_string(steps) +
                            " steps (" + path + ")");
  const double t = w.state().time_s;
  for (int b = 0; b < static_cast<int>(m.bodies.size()); ++b) {
    const Eigen::Vector3d x = x0[b] + v0[b] * t + 0.5 * kGravity * t * t;
    const Eigen::Vector3d v = v0[b] + kGravity * t;
    const double dx = (w.body_center_of_mass(b) - x).norm();
    const double dv = (body_velocity(w, b) - v).norm();
    check(dx <= tol && dv <= tol, m.bodies[b].name + "'s centre of mass at t = " + num(t) + " s (" +
                                      path + "): " + num(dx) +
                                      " m from x0 + v0 t + g t^2/2, velocity " + num(dv) +
                                      " m/s from v0 + g t (at most " + num(tol) + ")");
  }
}

// The sheet alone (the cloth fast path) after 300 steps: its state hash.
std::uint64_t sheet_hash(int threads) {
  mss::World w(mss::build_model(scene(false)));
  w.set_threads(threads);
  w.step_n(300);
  return w.state_hash();
}

void check_same_bits() {
  const std::uint64_t one = sheet_hash(1);
  const std::uint64_t two = sheet_hash(2);
  check(one == two, "the same bits on 1 and 2 threads (" + hex(one) + ", " + hex(two) + ")");
  const mss::IsaLevel best = mss::cpu_isa_level();
  for (int l = 0; l <= static_cast<int>(best); ++l) {
    const mss::IsaLevel level = static_cast<mss::IsaLevel>(l);
    std::string error;
    if (!mss::set_isa_level(level, &error)) {
      check(false, std::string("set_isa_level(") + mss::isa_name(level) + "): " + error);
      continue;
    }
    const std::uint64_t h = sheet_hash(1);
    check(h == one,
          std::string("the same bits at isa ") + mss::isa_level_name() + " (" + hex(h) + ")");
  }
  std::string error;
  mss::set_isa_level(best, &error);
}

}  // namespace

int main() {
  try {
    const mss::Model model = mss::build_model(scene(true));
    check_sizes(model);
    mss::World both(model);
    check_ballistic(both, 1000, 1e-9);
    mss::World alone(mss::build_model(scene(false)));
    check(alone.fast_path_active(),
          std::string("the sheet alone takes a fast path (") + alone.step_path() + ")");
    check_ballistic(alone, 1000, 1e-9);
    check_same_bits();
  } catch (const std::exception& e) {
    check(false, std::string("exception: ") + e.what());
  }
  if (failures > 0) {
    std::printf("free_fall: %d of %d checks failed\n", failures, checks);
    return 1;
  }
  std::printf("free_fall: all %d checks passed (isa %s)\n", checks, mss::isa_level_name());
  return 0;
}
