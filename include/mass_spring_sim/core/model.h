// The constant model: masses, springs, surface triangles and bodies, fixed once a scene is built
// (like MuJoCo's mjModel). Everything that changes while simulating lives in State (world_state.h).
//
// Node indices are global and flat: node n of body b is global index bodies[b].first_node + n.
// Shapes are documented beside each array; N = number of nodes, S = number of springs,
// T = number of surface triangles.
#pragma once

#include <Eigen/Core>
#include <array>
#include <limits>
#include <cstdint>
#include <string>
#include <vector>

#include "mass_spring_sim/core/settings.h"
#include "mass_spring_sim/core/unaligned.h"

namespace mass_spring_sim {

enum class BodyType { kCloth, kCube, kRope, kCustom, kMesh };

// Which builder family a spring comes from; used for display and for per-family parameters.
enum class SpringFamily : std::uint8_t {
  kEdge = 0,           // cloth/cube cell edges, rope segments, custom springs
  kShear = 1,          // cloth cell diagonals
  kBend = 2,           // cloth/rope springs to the node two away
  kFaceDiagonal = 3,   // cube face diagonals (paper Fig. 2)
  kSpaceDiagonal = 4,  // cube space diagonals (paper Fig. 2)
};

// Structure of arrays: spring s joins nodes i[s] and j[s]. Shapes: all S.
struct Springs {
  std::vector<int> i;                  // global node index
  std::vector<int> j;                  // global node index
  std::vector<double> stiffness;       // k [N/m], >= 0
  std::vector<double> damping;         // d [N*s/m], >= 0 (along the spring, Eq. 2)
  std::vector<double> rest_length;     // l0 [m], >= 0
  std::vector<SpringFamily> family;
  // Length [m] beyond which the spring breaks (tearing); +inf where no tear_strain is declared.
  std::vector<double> tear_length;

  int size() const { return static_cast<int>(i.size()); }
  void reserve(std::size_t n);
  void clear();
  void add(int a, int b, double k, double d, double l0, SpringFamily f,
           double tear = std::numeric_limits<double>::infinity());
};

// A rigid obstacle that nodes cannot enter (tool contact). Shapes in the scene frame at the
// obstacle's initial pose; World::set_obstacle_pose() moves it (an instrument following tf).
enum class ObstacleType { kPlane, kSphere, kCapsule };
struct Obstacle {
  std::string name;
  ObstacleType type = ObstacleType::kPlane;
  Eigen::Vector3d point{0.0, 0.0, 0.0};   // plane: a point on it; sphere: centre; capsule: end a
  Eigen::Vector3d normal{0.0, 0.0, 1.0};  // plane: unit normal, pointing to the free side
  Eigen::Vector3d end{0.0, 0.0, 0.0};     // capsule: end b
  double radius_m = 0.0;                  // sphere, capsule
  std::string frame_id;                   // tf frame to follow (ROS layer); empty: fixed
  // Coulomb friction (scene key friction: mu, or {static, kinetic}); 0: frictionless.
  double friction_static = 0.0;
  double friction_kinetic = 0.0;  // <= friction_static
  // Scene key surface (sphere, capsule): also kept off the bodies' triangles, not only their
  // nodes, so that a tool thinner than the node spacing does not pass between nodes.
  bool surface = false;
};

struct Body {
  std::string name;
  BodyType type = BodyType::kCustom;
  int first_node = 0;      // global index of local node 0
  int node_count = 0;
  int first_spring = 0;    // springs of this body are [first_spring, first_spring + spring_count)
  int spring_count = 0;
  int first_triangle = 0;  // triangles of this body are [first_triangle, first_triangle + count)
  int triangle_count = 0;
  // Builder grid, for tools that address nodes by (row, col) or (i, j, k); zero where unused.
  std::array<int, 3> grid{{0, 0, 0}};
  // With a scene damping_ratio: omega_1 [rad/s], the lowest elastic mode it was matched to
  // (modes.h); 0 otherwise.
  double lowest_omega_rad_per_s = 0.0;
};

struct Model {
  Settings settings;
  std::vector<Body> bodies;
  std::vector<double> mass;                     // m_i [kg], shape N, > 0 (lumped, M diagonal)
  std::vector<double> inv_mass;                 // 1/m_i [1/kg], shape N
  Springs springs;                              // shape S
  std::vector<std::array<int, 3>> triangles;    // global node indices, shape T
  Matrix3Xd initial_positions;           // x_0 [m], 3 x N
  Matrix3Xd initial_velocities;          // v_0 [m/s], 3 x N
  std::vector<std::uint8_t> initially_pinned;   // shape N, 1 = pinned at x_0
  std::vector<Obstacle> obstacles;              // declared only when a scene needs them
  bool has_tearing = false;                     // some spring has a finite tear_length

  int node_count() const { return static_cast<int>(mass.size()); }
  int spring_count() const { return springs.size(); }
  // Index into bodies, or -1.
  int find_body(const std::string& name) const;
  bool has_spring_damping() const;
};

// FNV-1a hash of everything constant that the physics reads (masses, springs, triangles, bodies,
// obstacles, gravity, the scene's time-step settings and bound): a saved state is only loaded
// into the scene it was saved from. Equal scenes built from equal files give equal fingerprints.
std::uint64_t model_fingerprint(const Model& model);

}  // namespace mass_spring_sim
