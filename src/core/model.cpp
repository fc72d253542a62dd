#include "mass_spring_sim/core/model.h"

namespace mass_spring_sim {

std::string body_type_name(BodyType type) {
  switch (type) {
    case BodyType::kCloth: return "cloth";
    case BodyType::kCube: return "cube";
    case BodyType::kRope: return "rope";
    case BodyType::kCustom: return "custom";
    case BodyType::kMesh: return "mesh";
  }
  return "unknown";
}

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

}  // namespace mass_spring_sim
