#include "mass_spring_sim/core/model.h"

#include "hash.h"

namespace mass_spring_sim {

void Springs::reserve(std::size_t n) {
  i.reserve(n);
  j.reserve(n);
  stiffness.reserve(n);
  damping.reserve(n);
  rest_length.reserve(n);
  family.reserve(n);
  tear_length.reserve(n);
}

void Springs::clear() {
  i.clear();
  j.clear();
  stiffness.clear();
  damping.clear();
  rest_length.clear();
  family.clear();
  tear_length.clear();
}

void Springs::add(int a, int b, double k, double d, double l0, SpringFamily f, double tear) {
  tear_length.push_back(tear);
  i.push_back(a);
  j.push_back(b);
  stiffness.push_back(k);
  damping.push_back(d);
  rest_length.push_back(l0);
  family.push_back(f);
}

int Model::find_body(const std::string& name) const {
  for (std::size_t b = 0; b < bodies.size(); ++b) {
    if (bodies[b].name == name) return static_cast<int>(b);
  }
  return -1;
}

bool Model::has_spring_damping() const {
  for (double d : springs.damping) {
    if (d > 0.0) return true;
  }
  return false;
}

std::uint64_t model_fingerprint(const Model& m) {
  Fnv1a h;
  h.value(m.node_count());
  h.array(m.mass);
  h.matrix(m.initial_positions);
  h.matrix(m.initial_velocities);
  h.array(m.initially_pinned);
  h.value(m.spring_count());
  h.array(m.springs.i);
  h.array(m.springs.j);
  h.array(m.springs.stiffness);
  h.array(m.springs.damping);
  h.array(m.springs.rest_length);
  h.array(m.springs.family);
  h.array(m.springs.tear_length);
  h.array(m.triangles);
  for (const Body& b : m.bodies) {
    h.text(b.name);
    h.value(b.first_node);
    h.value(b.node_count);
    h.value(b.first_spring);
    h.value(b.spring_count);
  }
  for (const Obstacle& o : m.obstacles) {
    h.text(o.name);
    h.value(o.type);
    h.bytes(o.point.data(), 3 * sizeof(double));
    h.bytes(o.normal.data(), 3 * sizeof(double));
    h.bytes(o.end.data(), 3 * sizeof(double));
    h.value(o.radius_m);
    // Only when declared: a frictionless scene keeps the fingerprint it had before friction.
    if (o.friction_static > 0.0 || o.friction_kinetic > 0.0) {
      h.value(o.friction_static);
      h.value(o.friction_kinetic);
    }
    if (o.surface) h.value(o.surface);  // as friction: only when declared
  }
  h.bytes(m.settings.gravity_m_per_s2.data(), 3 * sizeof(double));
  h.value(m.settings.time_step_auto);
  h.value(m.settings.time_step_s);
  h.value(m.settings.max_time_step_s);
  h.value(m.settings.time_step_bound);
  return h.get();
}

}  // namespace mass_spring_sim
