// Scenes shared by the benchmarks: the same cloth and cube for our World, the limit probe and
// Bullet. One place defines the physics so that every contender integrates the same system.
//
// Cloth: rows x cols nodes on a 1 m x 1 m square in the x-y plane, total mass 0.2 kg spread
// evenly, edge springs along the cell edges and both shear diagonals of every cell, all with the
// same stiffness and damping (Bullet's btDeformableMassSpringForce has one stiffness per force, so
// a uniform value keeps the comparison exact), two corners of row 0 pinned, gravity -9.81 m/s^2,
// no environmental damping. Springs: 2 rows cols - rows - cols (edges) plus
// 2 (rows-1)(cols-1) (shear).
#pragma once

#include <sstream>
#include <string>

#include "mass_spring_sim/core/scene.h"
#include "mass_spring_sim/core/world.h"

namespace mass_spring_sim {
namespace bench {

struct ClothSpec {
  int rows = 32;
  int cols = 32;
  double size_m = 1.0;
  double mass_kg = 0.2;              // total
  double stiffness_n_per_m = 500.0;  // edges and shear
  double damping_n_s_per_m = 0.05;   // edges and shear, along the spring (Eq. 2)
  double gravity_m_per_s2 = -9.81;   // along z
};

inline long cloth_spring_count(int rows, int cols) {
  return 2L * rows * cols - rows - cols + 2L * (rows - 1) * (cols - 1);
}

inline std::string cloth_yaml(const ClothSpec& s) {
  std::ostringstream y;
  y.precision(17);
  y << "gravity: [0.0, 0.0, " << s.gravity_m_per_s2 << "]\n"
    << "environment_damping: 0.0\n"
    << "time_step: auto\n"
    << "bodies:\n"
    << "  - name: cloth\n"
    << "    type: cloth\n"
    << "    rows: " << s.rows << "\n"
    << "    cols: " << s.cols << "\n"
    << "    size: [" << s.size_m << ", " << s.size_m << "]\n"
    << "    origin: [0.0, 0.0, 1.0]\n"
    << "    mass: " << s.mass_kg << "\n"
    << "    stiffness: " << s.stiffness_n_per_m << "\n"
    << "    damping: " << s.damping_n_s_per_m << "\n"
    << "    shear: {stiffness: " << s.stiffness_n_per_m << ", damping: " << s.damping_n_s_per_m
    << "}\n"
    << "    pinned: [0, " << s.cols - 1 << "]\n";
  return y.str();
}

// Cube of n x n x n cells, 0.4 m, 1 kg, edges + face diagonals + space diagonals (as the shipped
// config/cube.yaml), no gravity, free.
inline std::string cube_yaml(int cells) {
  std::ostringstream y;
  y << "gravity: [0.0, 0.0, 0.0]\n"
    << "environment_damping: 0.5\n"
    << "time_step: auto\n"
    << "bodies:\n"
    << "  - name: cube\n"
    << "    type: cube\n"
    << "    cells: [" << cells << ", " << cells << ", " << cells << "]\n"
    << "    size: [0.4, 0.4, 0.4]\n"
    << "    origin: [-0.2, -0.2, 0.3]\n"
    << "    mass: 1.0\n"
    << "    stiffness: 2000\n"
    << "    damping: 0.1\n"
    << "    edges: true\n"
    << "    face_diagonals: true\n"
    << "    space_diagonals: {stiffness: 1000}\n"
    << "    velocity: [0.1, 0.0, 0.0]\n";
  return y.str();
}

inline World make_world(const std::string& yaml) { return World(build_model(parse_scene(yaml))); }

}  // namespace bench
}  // namespace mass_spring_sim
