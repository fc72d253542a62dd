// What the body builders share (private to the core): the builder that collects one body's
// nodes, springs and triangles, the checker that names a bad key with its scene line, and the
// checks of sizes, masses and materials. builders.cpp builds cloths, cubes, ropes and custom
// bodies and assembles the model; build_mesh.cpp builds mesh bodies.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "mass_spring_sim/core/model.h"
#include "mass_spring_sim/core/scene.h"

namespace mass_spring_sim {
namespace building {

// Collects what one body adds to the model; global indices start at `base`.
struct BodyBuilder {
  Model& model;
  int base;

  int add_node(const Eigen::Vector3d& x, double m) {
    const int n = model.node_count();
    model.mass.push_back(m);
    model.inv_mass.push_back(1.0 / m);
    positions.push_back(x);
    return n - base;
  }
  // Spring between local nodes a and b with rest length = their initial distance.
  void add_spring(int a, int b, const SpringParams& p, SpringFamily f) {
    const double l0 = (positions[a] - positions[b]).norm();
    model.springs.add(base + a, base + b, p.stiffness_n_per_m, p.damping_n_s_per_m, l0, f,
                      tear_length(l0, p.tear_strain));
  }
  static double tear_length(double l0, double tear_strain) {
    return tear_strain > 0.0 ? l0 * (1.0 + tear_strain) : std::numeric_limits<double>::infinity();
  }
  void add_triangle(int a, int b, int c) {
    model.triangles.push_back({{base + a, base + b, base + c}});
  }
  std::vector<Eigen::Vector3d> positions;  // local, built here
};

class Checker {
 public:
  Checker(const Scene& scene, int body_index) : scene_(scene) {
    std::ostringstream p;
    p << "bodies[" << body_index << "]";
    prefix_ = p.str();
  }
  [[noreturn]] void fail(const std::string& key, const std::string& what) const {
    const std::string path = key.empty() ? prefix_ : prefix_ + "." + key;
    throw SceneError(scene_.where(path) + path + ": " + what);
  }
  template <typename T>
  void require(bool ok, const std::string& key, const std::string& rule, const T& got) const {
    if (ok) return;
    std::ostringstream m;
    m << rule << ", got " << got;
    fail(key, m.str());
  }
  void positive(double v, const std::string& key, const char* unit) const {
    require(std::isfinite(v) && v > 0.0, key, std::string("must be > 0 ") + unit, v);
  }
  void non_negative(double v, const std::string& key, const char* unit) const {
    require(std::isfinite(v) && v >= 0.0, key, std::string("must be >= 0 ") + unit, v);
  }
  void finite(const Eigen::Vector3d& v, const std::string& key) const {
    if (!v.allFinite()) fail(key, "must be finite");
  }
  // A family's values come from its own map (`key.stiffness`) or, where the map does not give
  // them, from the body's `stiffness` and `damping`: the message names the key that was written.
  void family(const SpringParams& p, const std::string& key) const {
    if (!p.enabled) return;
    non_negative(p.stiffness_n_per_m, written(key + ".stiffness", "stiffness"), "N/m");
    non_negative(p.damping_n_s_per_m, written(key + ".damping", "damping"), "N*s/m");
    non_negative(p.tear_strain, written(key + ".tear_strain", "tear_strain"), "(strain)");
  }
  std::string written(const std::string& key, const std::string& fallback) const {
    return scene_.key_lines.count(prefix_ + "." + key) ? key : fallback;
  }

 private:
  const Scene& scene_;
  std::string prefix_;
};

// Refuses a body that would take the scene over `limits` (scene.h) before it allocates anything;
// `nodes` and `springs` are this body's counts in floating point (builders.cpp).
void check_size(const Model& model, const SceneLimits& limits, const Checker& check,
                const std::string& key, const std::string& sizes, double nodes, double springs);
// Node mass from `mass` (total) or `node_mass` for a body of `count` nodes.
double node_mass(const BodySpec& spec, int count, const Checker& check);
// A material's keys: youngs_modulus > 0, the Poisson's ratio the lattice represents
// (`lattice_nu`, written `nu_text`, of a `what`), no stiffness given beside it (builders.cpp).
void check_material(const BodySpec& spec, const Checker& check, double lattice_nu,
                    const char* nu_text, const char* what, bool stiffness_given);

// A mesh body (scene key `file`), build_mesh.cpp.
void build_mesh(const Scene& scene, const BodySpec& spec, BodyBuilder& bb, const Checker& check,
                const SceneLimits& limits);

}  // namespace building
}  // namespace mass_spring_sim
