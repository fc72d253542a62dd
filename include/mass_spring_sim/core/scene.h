// The scene description: what a YAML scene file declares, as plain structs, and the loader.
// One format for the batch runner and the ROS node. See config/cloth.yaml for every key.
//
// Errors name the key and the value, and the line where yaml-cpp reports one:
//   "cloth.yaml:14: bodies[0].stiffness: must be >= 0 N/m, got -5"
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "mass_spring_sim/core/model.h"
#include "mass_spring_sim/core/settings.h"
#include "mass_spring_sim/core/unaligned.h"

namespace mass_spring_sim {

class SceneError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Parameters of one spring family. A family that is not declared is not built (costs nothing).
struct SpringParams {
  bool enabled = false;
  double stiffness_n_per_m = 0.0;
  double damping_n_s_per_m = 0.0;
  double tear_strain = 0.0;  // > 0: a spring stretched beyond (1 + tear_strain) l0 breaks
};

struct CustomSpring {
  int i = 0;
  int j = 0;
  double stiffness_n_per_m = 0.0;
  double damping_n_s_per_m = 0.0;
  double rest_length_m = -1.0;  // < 0: the initial distance
};

struct BodySpec {
  std::string name;
  BodyType type = BodyType::kCloth;
  Eigen::Vector3d origin_m{0.0, 0.0, 0.0};  // cloth/cube: position of node 0

  // cloth: rows x cols nodes in the x-y plane; node (r, c) = r*cols + c at
  // origin + (c * size.x/(cols-1), r * size.y/(rows-1), 0).
  int rows = 0;
  int cols = 0;
  Vector2dUnaligned cloth_size_m{1.0, 1.0};

  // cube: cells nx x ny x nz; node (i, j, k) = (k*(ny+1) + j)*(nx+1) + i at
  // origin + (i*sx/nx, j*sy/ny, k*sz/nz).
  std::array<int, 3> cells{{0, 0, 0}};
  Eigen::Vector3d cube_size_m{1.0, 1.0, 1.0};

  // rope: `rope_nodes` nodes from start (index 0) to end.
  int rope_nodes = 0;
  Eigen::Vector3d start_m{0.0, 0.0, 0.0};
  Eigen::Vector3d end_m{1.0, 0.0, 0.0};

  // Mass: exactly one of total (spread evenly over the nodes; a mesh's in proportion to its
  // nodes' shares) or per node, or for material bodies `density` below (lumped by each node's
  // share of the area or volume). Custom bodies give the mass of each node in their node list.
  std::optional<double> mass_kg;
  std::optional<double> node_mass_kg;

  // Spring families. cloth: edges (+ optional shear, bend); cube: edges, face_diagonals,
  // space_diagonals (each switchable); rope: edges (+ optional bend).
  SpringParams edges;
  SpringParams shear;
  SpringParams bend;
  SpringParams face_diagonals;
  SpringParams space_diagonals;

  // custom
  std::vector<Vector4dUnaligned> custom_nodes;   // x, y, z [m], mass [kg]
  std::vector<CustomSpring> custom_springs;
  std::vector<std::array<int, 3>> custom_triangles;
  std::vector<Eigen::Vector3d> custom_velocities;  // empty, or one per node

  // mesh: a triangle surface (.obj) or a tetrahedral mesh (.node/.ele), path relative to the
  // scene file; node n = vertex n of the file (0-based) at origin + scale * its coordinates.
  std::string mesh_file;
  double mesh_scale = 1.0;

  double body_tear_strain = 0.0;  // custom bodies: tear_strain of all their springs

  // cloth and cube from a material instead of raw stiffness and mass (builders.cpp,
  // material_cloth, material_cube): youngs_modulus [Pa], thickness [m, cloth], poisson_ratio
  // (must be 1/3 for cloth, 1/4 for a cube, see there), density [kg/m^3] (instead of mass:
  // node masses by their share of the area or volume, build_cloth, build_cube).
  std::optional<double> youngs_modulus_pa;
  std::optional<double> poisson_ratio;
  std::optional<double> thickness_m;
  std::optional<double> density_kg_per_m3;
  // Instead of raw damping: the damping ratio of the body's lowest elastic mode, given to it by
  // spring damping proportional to stiffness (builders.cpp, apply_damping_ratio).
  std::optional<double> damping_ratio;
  Eigen::Vector3d initial_velocity_m_per_s{0.0, 0.0, 0.0};  // added to every node
  std::vector<int> pinned;  // local node indices
};

struct Scene {
  Settings settings;
  std::vector<BodySpec> bodies;
  std::vector<Obstacle> obstacles;
  std::string source = "<scene>";  // file name used in messages
  std::string directory;            // of the scene file: mesh paths are relative to it
  // Line (1-based) of each key the parser saw, by path: "time_step", "bodies[0].stiffness".
  // Lets build_model() name the line of a value it rejects.
  std::map<std::string, int> key_lines;

  // "cloth.yaml:14: " for a key the parser saw, "cloth.yaml: " otherwise.
  std::string where(const std::string& key) const;
};

// Parses YAML text. Throws SceneError naming the key, the value and the line.
Scene parse_scene(const std::string& yaml_text, const std::string& source_name = "<scene>");
// Reads and parses a file. Throws SceneError (also for a missing or unreadable file).
Scene load_scene_file(const std::string& path);

// Size limits of a scene, checked by build_model() before a body allocates anything, so that a
// scene file (or a ~load_scene request) cannot exhaust memory: `rows: 1000000000` is refused
// with a message naming the key instead of asking for 10^18 nodes. Counts are over the whole
// scene (all bodies); values above INT_MAX act as INT_MAX (indices are int). At the defaults a
// model and its world take a few hundred MB at most. The ROS node may pass tighter limits.
struct SceneLimits {
  static constexpr std::int64_t kDefaultMaxNodes = 1000000;
  static constexpr std::int64_t kDefaultMaxSprings = 5000000;
  // A body with damping_ratio has its lowest mode solved at load (modes.h), which factors a
  // sparse matrix of the body: its free nodes are limited (measured cost: README, damping_ratio).
  static constexpr std::int64_t kDefaultMaxModalNodes = 3000;
  std::int64_t max_nodes = kDefaultMaxNodes;
  std::int64_t max_springs = kDefaultMaxSprings;
  std::int64_t max_modal_nodes = kDefaultMaxModalNodes;
};

// Builds the constant model from a scene (builders.cpp). Throws SceneError for a body that
// cannot be built (too few nodes, zero size, index out of range, duplicate name...) and for a
// scene over `limits` (the message names the key that sets the size, and the limit).
Model build_model(const Scene& scene, const SceneLimits& limits = SceneLimits{});

}  // namespace mass_spring_sim
