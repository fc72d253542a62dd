// Builders: cloth, cube, rope and custom bodies from their scene description (scene.h), and
// build_model(), which validates every value and assembles the constant model (mesh bodies:
// build_mesh.cpp; what the builders share: body_builder.h).
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cctype>
#include <limits>
#include <map>
#include <set>
#include <sstream>

#include "body_builder.h"
#include "mass_spring_sim/core/checks.h"
#include "mass_spring_sim/core/scene.h"
#include "modes.h"

namespace mass_spring_sim {

namespace building {

// Refuses a body that would take the scene over `limits` (scene.h), before it allocates
// anything. `nodes` and `springs` are this body's counts, computed in floating point from the
// declared sizes: in int, rows * cols of two values up to 1e9 overflows (undefined behaviour,
// found by fuzz/fuzz_scene.cpp) and the loops would then ask for terabytes. `key` is the key
// that sets the size, `sizes` says how the count came about ("rows x cols 100000 x 100000").
void check_size(const Model& model, const SceneLimits& limits, const Checker& check,
                const std::string& key, const std::string& sizes, double nodes, double springs) {
  // Node and spring indices are int: no limit may go past that, whatever the caller asks.
  constexpr double kIntMax = static_cast<double>(std::numeric_limits<int>::max());
  const double max_nodes = std::min(static_cast<double>(limits.max_nodes), kIntMax);
  const double max_springs = std::min(static_cast<double>(limits.max_springs), kIntMax);
  auto count = [](double v) {
    std::ostringstream s;
    if (v < 9e18) {
      s << static_cast<long long>(v);
    } else {
      s << v;
    }
    return s.str();
  };
  auto before = [&count](int n) {
    return n > 0 ? " (+ " + count(n) + " in the bodies before)" : std::string();
  };
  if (model.node_count() + nodes > max_nodes) {
    check.fail(key, "scene too large: " + sizes + " = " + count(nodes) + " nodes" +
                        before(model.node_count()) + ", limit " + count(max_nodes) +
                        " nodes in a scene");
  }
  if (model.spring_count() + springs > max_springs) {
    check.fail(key, "scene too large: " + sizes + " gives " + count(springs) + " springs" +
                        before(model.spring_count()) + ", limit " + count(max_springs) +
                        " springs in a scene");
  }
}

// Node mass from `mass` (total) or `node_mass` for a body of `count` nodes.
double node_mass(const BodySpec& spec, int count, const Checker& check) {
  if (spec.mass_kg && spec.node_mass_kg) {
    check.fail("mass", "give either mass (total) or node_mass, not both");
  }
  if (spec.mass_kg) {
    check.positive(*spec.mass_kg, "mass", "kg");
    return *spec.mass_kg / count;
  }
  if (spec.node_mass_kg) {
    check.positive(*spec.node_mass_kg, "node_mass", "kg");
    return *spec.node_mass_kg;
  }
  check.fail("mass", "missing: give mass (kg, total) or node_mass (kg)");
}

// What every material body checks: E > 0, a Poisson's ratio the lattice can represent
// (`lattice_nu`, with `why` saying which lattice), and no raw stiffness beside the material.
void check_material(const BodySpec& spec, const Checker& check, double lattice_nu,
                    const char* lattice_nu_text, const char* why, bool raw_stiffness) {
  check.positive(*spec.youngs_modulus_pa, "youngs_modulus", "Pa");
  if (spec.poisson_ratio && !(std::abs(*spec.poisson_ratio - lattice_nu) <= 0.01)) {
    std::ostringstream m;
    m << why << " can only represent a Poisson's ratio of " << lattice_nu_text
      << " (Cauchy relation), got " << *spec.poisson_ratio;
    check.fail("poisson_ratio", m.str());
  }
  if (raw_stiffness) {
    check.fail("stiffness", "give either a material (youngs_modulus) or a stiffness, not both");
  }
  if (spec.density_kg_per_m3) {
    check.positive(*spec.density_kg_per_m3, "density", "kg/m^3");
    if (spec.mass_kg || spec.node_mass_kg) check.fail("density", "give either density or mass");
  }
}

}  // namespace building

namespace {

using building::BodyBuilder;
using building::build_mesh;
using building::Checker;
using building::check_material;
using building::check_size;
using building::node_mass;

// A cloth given by its material: spring constants that make the lattice behave, for small
// uniform strains, as an isotropic membrane of Young's modulus E and thickness t.
//
// Derivation (Cauchy-Born, square cells of side h): the strain energy per area of edge springs k
// and both cell diagonals k_d is
//   W = 1/2 (k + k_d)(e_xx^2 + e_yy^2) + k_d e_xx e_yy + 2 k_d e_xy^2,
// an isotropic membrane (C11 = E t/(1 - nu^2), C12 = nu C11, C66 = (C11 - C12)/2) only for
// k_d = k/2, and then nu = C12/C11 = 1/3 whatever k: a spring lattice cannot represent any other
// Poisson's ratio (the Cauchy relation; Lloyd, Szekely and Harders, IEEE TVCG 13(5), 2007, make
// the same point for triangle meshes). Matching C11: k = 3/4 E t, k_d = 3/8 E t. As in Van
// Gelder's area-weighted rule (J. Graphics Tools 3(2), 1998), an edge spring takes this share per
// adjacent cell: a border edge, with one cell, gets half. Mass, with `density` rho: by area,
// rho t A_cell / 4 from each adjacent cell to a node (A_cell = h^2), the same cell-by-cell
// sharing as the springs' (build_cloth); without it, `mass` or `node_mass` as for any cloth.
void material_cloth(const BodySpec& spec, BodySpec* out, const Checker& check) {
  const double E = *spec.youngs_modulus_pa;
  check_material(spec, check, 1.0 / 3.0, "1/3", "a spring lattice (edges and both diagonals)",
                 spec.edges.enabled || spec.shear.enabled);
  if (!spec.thickness_m) check.fail("thickness", "missing: a material cloth needs a thickness (m)");
  check.positive(*spec.thickness_m, "thickness", "m");
  const double dx = spec.cloth_size_m.x() / (spec.cols - 1);
  const double dy = spec.cloth_size_m.y() / (spec.rows - 1);
  if (std::abs(dx - dy) > 1e-3 * std::max(dx, dy)) {
    std::ostringstream m;
    m << "a material cloth needs square cells: size/(cols-1) = " << dx << " m but size/(rows-1) = "
      << dy << " m";
    check.fail("size", m.str());
  }
  const double et = E * *spec.thickness_m;
  out->edges = SpringParams{true, 0.75 * et, spec.edges.damping_n_s_per_m, spec.edges.tear_strain};
  out->shear = SpringParams{true, 0.375 * et, spec.edges.damping_n_s_per_m, spec.edges.tear_strain};
}

// A cube given by its material: spring constants that make the lattice behave, for small uniform
// strains, as an isotropic solid of Young's modulus E. Our own derivation (Cauchy-Born, as for
// the cloth above), for cubic cells of side h and V = h^3:
//
// A spring of stiffness k, rest length l and direction n stores 1/2 k l^2 (n.eps.n)^2 under a
// uniform small strain eps, so the lattice's elasticity tensor is C_ijkl = 1/V sum k l^2 n_i n_j
// n_k n_l over the springs of one cell. Per cell there are 3 edges (k_e, l = h, along x, y, z),
// 6 face diagonals (k_f, l = h sqrt 2, two per plane) and 4 space diagonals (k_s, l = h sqrt 3):
//   C11 = (k_e + 2 k_f + 4/3 k_s) / h,   C12 = C44 = (k_f + 4/3 k_s) / h.
// C12 = C44 holds for any k (the Cauchy relation of central forces): the lattice has Lame
// constants lambda = mu and so Poisson's ratio nu = lambda / (2 (lambda + mu)) = 1/4 only, any
// other value is refused. Isotropy (C11 - C12 = 2 C44) needs k_e = k_f + 8/3 k_s; then
// E = mu (3 lambda + 2 mu)/(lambda + mu) = 5/2 mu, i.e. k_f + 4/3 k_s = 2/5 E h. One degree of
// freedom is left; we give the face and space diagonals equal shares of mu (k_f = 4/3 k_s):
//   k_e = 3/5 E h,   k_f = 1/5 E h,   k_s = 3/20 E h.
// (Lloyd, Szekely and Harders, IEEE TVCG 13(5), 2007, reach the same limit, nu = 1/4, for
// tetrahedral spring meshes.) Each cell adds its share to the springs it touches, a quarter of
// k_e to each of its 12 edges and half of k_f to each of its 12 face diagonals (build_cube), so
// springs on the surface of the block get the share of the cells they border: a uniform strain
// then stores exactly V_block W, with no stiff or soft skin. Mass, with `density` rho: by
// volume, each cell gives rho V / 8 to each of its 8 corners (build_cube), so a node weighs rho
// times its share of the block: V / 8 at a corner, V / 4 on an edge, V / 2 on a face, V inside.
// Spread evenly instead, a corner of a 4^3 block would weigh 4.1 times its share and an inner
// node half of it: right statics, but dynamics off by the boundary's share of the nodes, O(h).
// Without `density`, `mass` or `node_mass` as for any cube. Compression test:
// test_surgical.cpp, Materials.CubeCompression; the modes: test_materials.cpp, Lumping.*.
void material_cube(const BodySpec& spec, BodySpec* out, const Checker& check) {
  const double E = *spec.youngs_modulus_pa;
  check_material(spec, check, 0.25, "1/4",
                 "a cube lattice (edges, face and space diagonals)",
                 spec.edges.enabled || spec.face_diagonals.enabled ||
                     spec.space_diagonals.enabled);
  const Eigen::Vector3d h(spec.cube_size_m.x() / spec.cells[0],
                          spec.cube_size_m.y() / spec.cells[1],
                          spec.cube_size_m.z() / spec.cells[2]);
  if (h.maxCoeff() - h.minCoeff() > 1e-3 * h.maxCoeff()) {
    std::ostringstream m;
    m << "a material cube needs cubic cells: size/cells = [" << h.x() << ", " << h.y() << ", "
      << h.z() << "] m";
    check.fail("size", m.str());
  }
  const double eh = E * h.x();
  const double d = spec.edges.damping_n_s_per_m;
  const double tear = spec.body_tear_strain;
  out->edges = SpringParams{true, 0.6 * eh, d, tear};
  out->face_diagonals = SpringParams{true, 0.2 * eh, d, tear};
  out->space_diagonals = SpringParams{true, 0.15 * eh, d, tear};
}

// The cloth's springs and surface triangles over its rows x cols grid of nodes (row-major).
void add_cloth_springs(const BodySpec& spec, bool material, BodyBuilder& bb) {
  const int rows = spec.rows;
  const int cols = spec.cols;
  auto id = [cols](int r, int c) { return r * cols + c; };
  // Edge springs along the cell edges (paper Fig. 1). With a material, a border edge has one
  // adjacent cell instead of two and half the stiffness (material_cloth).
  SpringParams border = spec.edges;
  if (material) border.stiffness_n_per_m *= 0.5;
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      const bool row_border = r == 0 || r == rows - 1;
      const bool col_border = c == 0 || c == cols - 1;
      if (c + 1 < cols) {
        bb.add_spring(id(r, c), id(r, c + 1), row_border ? border : spec.edges,
                      SpringFamily::kEdge);
      }
      if (r + 1 < rows) {
        bb.add_spring(id(r, c), id(r + 1, c), col_border ? border : spec.edges,
                      SpringFamily::kEdge);
      }
    }
  }
  if (spec.shear.enabled) {  // both diagonals of every cell
    for (int r = 0; r + 1 < rows; ++r) {
      for (int c = 0; c + 1 < cols; ++c) {
        bb.add_spring(id(r, c), id(r + 1, c + 1), spec.shear, SpringFamily::kShear);
        bb.add_spring(id(r, c + 1), id(r + 1, c), spec.shear, SpringFamily::kShear);
      }
    }
  }
  if (spec.bend.enabled) {  // to the node two away along rows and columns
    for (int r = 0; r < rows; ++r) {
      for (int c = 0; c < cols; ++c) {
        if (c + 2 < cols) bb.add_spring(id(r, c), id(r, c + 2), spec.bend, SpringFamily::kBend);
        if (r + 2 < rows) bb.add_spring(id(r, c), id(r + 2, c), spec.bend, SpringFamily::kBend);
      }
    }
  }
  for (int r = 0; r + 1 < rows; ++r) {
    for (int c = 0; c + 1 < cols; ++c) {
      bb.add_triangle(id(r, c), id(r, c + 1), id(r + 1, c + 1));
      bb.add_triangle(id(r, c), id(r + 1, c + 1), id(r + 1, c));
    }
  }
}

void build_cloth(const BodySpec& input, BodyBuilder& bb, Body& body, const Checker& check,
                 const SceneLimits& limits) {
  BodySpec spec = input;
  check.require(spec.rows >= 2, "rows", "must be >= 2", spec.rows);
  check.require(spec.cols >= 2, "cols", "must be >= 2", spec.cols);
  check.positive(spec.cloth_size_m.x(), "size[0]", "m");
  check.positive(spec.cloth_size_m.y(), "size[1]", "m");
  const bool material = spec.youngs_modulus_pa.has_value();
  if (material) material_cloth(input, &spec, check);
  check.require(spec.edges.enabled, "stiffness", "missing: edge springs need a stiffness", "none");
  {
    const double r = spec.rows, c = spec.cols;
    const double springs = r * (c - 1) + c * (r - 1) +
                           (spec.shear.enabled ? 2 * (r - 1) * (c - 1) : 0.0) +
                           (spec.bend.enabled ? r * (c - 2) + c * (r - 2) : 0.0);
    check_size(bb.model, limits, check, "rows",
               "rows x cols " + std::to_string(spec.rows) + " x " + std::to_string(spec.cols),
               r * c, springs);
  }
  if (!material && spec.density_kg_per_m3) {
    check.fail("density", "needs a material (youngs_modulus), or give mass");
  }
  const int rows = spec.rows;
  const int cols = spec.cols;
  const double dx = spec.cloth_size_m.x() / (cols - 1);
  const double dy = spec.cloth_size_m.y() / (rows - 1);
  // With a density, lumped by area (material_cloth): node (r, c) gets rho t dx dy / 4 from each
  // of its cells_r(r) cells_c(c) adjacent cells, so the nodes sum to rho t (rows - 1)(cols - 1)
  // dx dy = rho t A. Otherwise every node the same mass.
  const bool by_area = material && spec.density_kg_per_m3;
  const double m = by_area ? 0.0 : node_mass(spec, rows * cols, check);
  const double quarter = by_area ? *spec.density_kg_per_m3 * *spec.thickness_m * (dx * dy) / 4.0
                                 : 0.0;
  auto cells_r = [rows](int r) { return (r > 0) + (r < rows - 1); };
  auto cells_c = [cols](int c) { return (c > 0) + (c < cols - 1); };
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      bb.add_node(spec.origin_m + Eigen::Vector3d(c * dx, r * dy, 0.0),
                  by_area ? quarter * (cells_r(r) * cells_c(c)) : m);
    }
  }
  add_cloth_springs(spec, material, bb);
  body.grid = {{rows, cols, 0}};
}

// The cube's lattice: node (i, j, k) of (nx + 1) (ny + 1) (nz + 1), x fastest; cells_x(i) is the
// number of cells along x that touch lattice plane i (1 on the block's faces, 2 inside).
struct CubeLattice {
  int nx, ny, nz;
  int id(int i, int j, int k) const { return (k * (ny + 1) + j) * (nx + 1) + i; }
  int cells_x(int i) const { return (i > 0) + (i < nx); }
  int cells_y(int j) const { return (j > 0) + (j < ny); }
  int cells_z(int k) const { return (k > 0) + (k < nz); }
};

// The cube's cells, size and families, and its node and spring counts against the limits.
void check_cube(const BodySpec& spec, const BodyBuilder& bb, const Checker& check,
                const SceneLimits& limits) {
  const int nx = spec.cells[0], ny = spec.cells[1], nz = spec.cells[2];
  if (!spec.edges.enabled && !spec.face_diagonals.enabled && !spec.space_diagonals.enabled) {
    check.fail("edges", "a cube needs at least one spring family (edges, face_diagonals, "
                        "space_diagonals) and a stiffness");
  }
  const double x = nx, y = ny, z = nz;
  const double edges = x * (y + 1) * (z + 1) + (x + 1) * y * (z + 1) + (x + 1) * (y + 1) * z;
  const double faces = 2 * ((x + 1) * y * z + x * (y + 1) * z + x * y * (z + 1));
  const double springs = (spec.edges.enabled ? edges : 0.0) +
                         (spec.face_diagonals.enabled ? faces : 0.0) +
                         (spec.space_diagonals.enabled ? 4 * x * y * z : 0.0);
  check_size(bb.model, limits, check, "cells",
             "cells " + std::to_string(nx) + " x " + std::to_string(ny) + " x " +
                 std::to_string(nz),
             (x + 1) * (y + 1) * (z + 1), springs);
}

// Each family is generated over the lattice, not per cell, so that a spring shared by two cells
// is created once (paper Fig. 2). With a material, a spring gets the share of the cells it
// borders (material_cube): `cells` of them out of `full` inside the block.
void add_cube_springs(const BodySpec& spec, const CubeLattice& c, bool material,
                      BodyBuilder& bb) {
  auto share = [material](const SpringParams& p, int cells, int full) {
    SpringParams q = p;
    if (material) q.stiffness_n_per_m *= static_cast<double>(cells) / full;
    return q;
  };
  const int nx = c.nx, ny = c.ny, nz = c.nz;
  auto id = [&c](int i, int j, int k) { return c.id(i, j, k); };
  if (spec.edges.enabled) {
    const SpringParams& p = spec.edges;
    const SpringFamily f = SpringFamily::kEdge;
    for (int k = 0; k <= nz; ++k)
      for (int j = 0; j <= ny; ++j)
        for (int i = 0; i <= nx; ++i) {  // an edge touches up to 4 cells
          const int a = id(i, j, k);
          if (i < nx)
            bb.add_spring(a, id(i + 1, j, k), share(p, c.cells_y(j) * c.cells_z(k), 4), f);
          if (j < ny)
            bb.add_spring(a, id(i, j + 1, k), share(p, c.cells_x(i) * c.cells_z(k), 4), f);
          if (k < nz)
            bb.add_spring(a, id(i, j, k + 1), share(p, c.cells_x(i) * c.cells_y(j), 4), f);
        }
  }
  if (spec.face_diagonals.enabled) {
    const SpringFamily f = SpringFamily::kFaceDiagonal;
    for (int k = 0; k <= nz; ++k)
      for (int j = 0; j <= ny; ++j)
        for (int i = 0; i <= nx; ++i) {  // a face touches up to 2 cells
          if (j < ny && k < nz) {  // face normal to x
            const SpringParams p = share(spec.face_diagonals, c.cells_x(i), 2);
            bb.add_spring(id(i, j, k), id(i, j + 1, k + 1), p, f);
            bb.add_spring(id(i, j + 1, k), id(i, j, k + 1), p, f);
          }
          if (i < nx && k < nz) {  // face normal to y
            const SpringParams p = share(spec.face_diagonals, c.cells_y(j), 2);
            bb.add_spring(id(i, j, k), id(i + 1, j, k + 1), p, f);
            bb.add_spring(id(i + 1, j, k), id(i, j, k + 1), p, f);
          }
          if (i < nx && j < ny) {  // face normal to z
            const SpringParams p = share(spec.face_diagonals, c.cells_z(k), 2);
            bb.add_spring(id(i, j, k), id(i + 1, j + 1, k), p, f);
            bb.add_spring(id(i + 1, j, k), id(i, j + 1, k), p, f);
          }
        }
  }
  if (spec.space_diagonals.enabled) {
    const SpringParams& p = spec.space_diagonals;
    const SpringFamily f = SpringFamily::kSpaceDiagonal;
    for (int k = 0; k < nz; ++k)
      for (int j = 0; j < ny; ++j)
        for (int i = 0; i < nx; ++i) {
          bb.add_spring(id(i, j, k), id(i + 1, j + 1, k + 1), p, f);
          bb.add_spring(id(i + 1, j, k), id(i, j + 1, k + 1), p, f);
          bb.add_spring(id(i, j + 1, k), id(i + 1, j, k + 1), p, f);
          bb.add_spring(id(i, j, k + 1), id(i + 1, j + 1, k), p, f);
        }
  }
}

// Surface: two triangles per boundary quad, wound so the normal points out of the cube.
void add_cube_surface(const CubeLattice& c, BodyBuilder& bb) {
  const int nx = c.nx, ny = c.ny, nz = c.nz;
  auto id = [&c](int i, int j, int k) { return c.id(i, j, k); };
  auto quad = [&bb](int a, int b, int q, int d) {  // a-b-q-d counter-clockwise from outside
    bb.add_triangle(a, b, q);
    bb.add_triangle(a, q, d);
  };
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      quad(id(i, j, 0), id(i, j + 1, 0), id(i + 1, j + 1, 0), id(i + 1, j, 0));      // -z
      quad(id(i, j, nz), id(i + 1, j, nz), id(i + 1, j + 1, nz), id(i, j + 1, nz));  // +z
    }
  for (int k = 0; k < nz; ++k)
    for (int i = 0; i < nx; ++i) {
      quad(id(i, 0, k), id(i + 1, 0, k), id(i + 1, 0, k + 1), id(i, 0, k + 1));      // -y
      quad(id(i, ny, k), id(i, ny, k + 1), id(i + 1, ny, k + 1), id(i + 1, ny, k));  // +y
    }
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j) {
      quad(id(0, j, k), id(0, j, k + 1), id(0, j + 1, k + 1), id(0, j + 1, k));      // -x
      quad(id(nx, j, k), id(nx, j + 1, k), id(nx, j + 1, k + 1), id(nx, j, k + 1));  // +x
    }
}

void build_cube(const BodySpec& input, BodyBuilder& bb, Body& body, const Checker& check,
                const SceneLimits& limits) {
  BodySpec spec = input;
  const int nx = spec.cells[0], ny = spec.cells[1], nz = spec.cells[2];
  check.require(nx >= 1, "cells[0]", "must be >= 1", nx);
  check.require(ny >= 1, "cells[1]", "must be >= 1", ny);
  check.require(nz >= 1, "cells[2]", "must be >= 1", nz);
  check.positive(spec.cube_size_m.x(), "size[0]", "m");
  check.positive(spec.cube_size_m.y(), "size[1]", "m");
  check.positive(spec.cube_size_m.z(), "size[2]", "m");
  const bool material = spec.youngs_modulus_pa.has_value();
  if (material) material_cube(input, &spec, check);
  check_cube(spec, bb, check, limits);
  if (!material && spec.density_kg_per_m3) {
    check.fail("density", "needs a material (youngs_modulus), or give mass");
  }
  const CubeLattice c{nx, ny, nz};
  const int count = (nx + 1) * (ny + 1) * (nz + 1);
  const Eigen::Vector3d h(spec.cube_size_m.x() / nx, spec.cube_size_m.y() / ny,
                          spec.cube_size_m.z() / nz);
  // With a density, lumped by volume (material_cube): node (i, j, k) gets rho V_cell / 8 from
  // each of its cells_x(i) cells_y(j) cells_z(k) adjacent cells; sum_i cells_x(i) = 2 nx, so
  // the nodes sum to rho nx ny nz V_cell = rho V. Otherwise every node the same mass.
  const bool by_volume = material && spec.density_kg_per_m3;
  const double m = by_volume ? 0.0 : node_mass(spec, count, check);
  const double eighth =
      by_volume ? *spec.density_kg_per_m3 * (h.x() * h.y() * h.z()) / 8.0 : 0.0;
  for (int k = 0; k <= nz; ++k) {
    for (int j = 0; j <= ny; ++j) {
      for (int i = 0; i <= nx; ++i) {
        bb.add_node(spec.origin_m + Eigen::Vector3d(i * h.x(), j * h.y(), k * h.z()),
                    by_volume ? eighth * (c.cells_x(i) * c.cells_y(j) * c.cells_z(k)) : m);
      }
    }
  }
  add_cube_springs(spec, c, material, bb);
  add_cube_surface(c, bb);
  body.grid = {{nx + 1, ny + 1, nz + 1}};
}

void build_rope(const BodySpec& spec, BodyBuilder& bb, Body& body, const Checker& check,
                const SceneLimits& limits) {
  check.require(spec.rope_nodes >= 2, "nodes", "must be >= 2", spec.rope_nodes);
  check.finite(spec.start_m, "start");
  check.finite(spec.end_m, "end");
  if ((spec.end_m - spec.start_m).norm() <= 0.0) check.fail("end", "must differ from start");
  check.require(spec.edges.enabled, "stiffness", "missing: rope springs need a stiffness", "none");
  const double nodes = spec.rope_nodes;
  check_size(bb.model, limits, check, "nodes", "nodes " + std::to_string(spec.rope_nodes), nodes,
             (nodes - 1) + (spec.bend.enabled ? nodes - 2 : 0.0));
  const int n = spec.rope_nodes;
  const double m = node_mass(spec, n, check);
  for (int k = 0; k < n; ++k) {
    const double t = static_cast<double>(k) / (n - 1);
    bb.add_node(spec.start_m + t * (spec.end_m - spec.start_m), m);
  }
  for (int k = 0; k + 1 < n; ++k) bb.add_spring(k, k + 1, spec.edges, SpringFamily::kEdge);
  if (spec.bend.enabled) {
    for (int k = 0; k + 2 < n; ++k) bb.add_spring(k, k + 2, spec.bend, SpringFamily::kBend);
  }
  body.grid = {{n, 0, 0}};
}

void build_custom(const BodySpec& spec, BodyBuilder& bb, const Checker& check,
                  const SceneLimits& limits) {
  // The lists are already in memory (bounded by the file), but the world built from them is not.
  check_size(bb.model, limits, check, "nodes", std::to_string(spec.custom_nodes.size()) + " listed",
             static_cast<double>(spec.custom_nodes.size()), 0.0);
  check_size(bb.model, limits, check, "springs",
             std::to_string(spec.custom_springs.size()) + " listed", 0.0,
             static_cast<double>(spec.custom_springs.size()));
  const int n = static_cast<int>(spec.custom_nodes.size());
  check.require(n >= 1, "nodes", "must list at least one node", n);
  for (int k = 0; k < n; ++k) {
    const Vector4dUnaligned& row = spec.custom_nodes[k];
    const std::string key = "nodes[" + std::to_string(k) + "]";
    check.finite(row.head<3>(), key);
    check.positive(row[3], key + "[3]", "kg (mass)");
    bb.add_node(row.head<3>(), row[3]);
  }
  for (std::size_t s = 0; s < spec.custom_springs.size(); ++s) {
    const CustomSpring& cs = spec.custom_springs[s];
    const std::string key = "springs[" + std::to_string(s) + "]";
    check.require(cs.i >= 0 && cs.i < n, key + "[0]", "node index out of range 0.." +
                  std::to_string(n - 1), cs.i);
    check.require(cs.j >= 0 && cs.j < n, key + "[1]", "node index out of range 0.." +
                  std::to_string(n - 1), cs.j);
    check.require(cs.i != cs.j, key, "a spring must join two different nodes, got i = j =", cs.i);
    check.non_negative(cs.stiffness_n_per_m, key + "[2]", "N/m (stiffness)");
    check.non_negative(cs.damping_n_s_per_m, key + "[3]", "N*s/m (damping)");
    if (cs.rest_length_m >= 0.0 || std::isnan(cs.rest_length_m)) {
      check.non_negative(cs.rest_length_m, key + "[4]", "m (rest length)");
      bb.model.springs.add(bb.base + cs.i, bb.base + cs.j, cs.stiffness_n_per_m,
                           cs.damping_n_s_per_m, cs.rest_length_m, SpringFamily::kEdge,
                           BodyBuilder::tear_length(cs.rest_length_m, spec.body_tear_strain));
    } else {
      bb.add_spring(cs.i, cs.j,
                    SpringParams{true, cs.stiffness_n_per_m, cs.damping_n_s_per_m,
                                 spec.body_tear_strain},
                    SpringFamily::kEdge);
    }
  }
  for (std::size_t t = 0; t < spec.custom_triangles.size(); ++t) {
    const auto& tri = spec.custom_triangles[t];
    for (int c = 0; c < 3; ++c) {
      check.require(tri[c] >= 0 && tri[c] < n,
                    "triangles[" + std::to_string(t) + "][" + std::to_string(c) + "]",
                    "node index out of range 0.." + std::to_string(n - 1), tri[c]);
    }
    bb.add_triangle(tri[0], tri[1], tri[2]);
  }
  if (!spec.custom_velocities.empty()) {
    check.require(static_cast<int>(spec.custom_velocities.size()) == n, "velocities",
                  "must give one velocity per node (" + std::to_string(n) + ")",
                  spec.custom_velocities.size());
    for (int k = 0; k < n; ++k) check.finite(spec.custom_velocities[k], "velocities");
  }
}

// A body's `damping_ratio` zeta: spring damping proportional to stiffness, d_s = beta k_s, so
// that the damping matrix is C = beta K + c M (c: the scene's environment_damping). That is
// Rayleigh damping, under which every mode n of the linearised body keeps its shape and has the
// ratio zeta_n = c / (2 omega_n) + beta omega_n / 2 (Bathe, Finite Element Procedures, 9.3.3).
// Solving for mode 1 at omega_1 (modes.h) gives
//   beta = (2 zeta - c / omega_1) / omega_1   [s],
// so the lowest elastic mode has exactly the requested ratio, environment damping included.
// Limits: higher modes are damped more, zeta_n ~ zeta omega_n / omega_1 (overdamped above
// omega_1 / zeta); the top mode's ratio shortens the critical step (stability.cpp, Eq. 9 with
// damping); omega_1 is that of the initial shape and pins (cuts, tears and live edits of the
// environment damping do not re-match it); bodies with zero-stiffness deformations (flat cloth,
// straight rope) have no lowest elastic mode and are refused.
void apply_damping_ratio(const Scene& scene, int b, const SceneLimits& limits, Model* model) {
  const BodySpec& spec = scene.bodies[b];
  const Checker check(scene, b);
  const double zeta = *spec.damping_ratio;
  check.require(std::isfinite(zeta) && zeta >= 0.0 && zeta <= 1.0, "damping_ratio",
                "must be >= 0 and <= 1", zeta);
  Body& body = model->bodies[b];
  for (int s = body.first_spring; s < body.first_spring + body.spring_count; ++s) {
    if (model->springs.damping[s] > 0.0) {
      std::ostringstream m;
      m << "give either damping_ratio or damping (N*s/m), not both, got damping "
        << model->springs.damping[s];
      check.fail("damping_ratio", m.str());
    }
  }
  int free_nodes = 0;
  for (int n = 0; n < body.node_count; ++n)
    free_nodes += !model->initially_pinned[body.first_node + n];
  check.require(free_nodes <= limits.max_modal_nodes, "damping_ratio",
                "needs a body of at most " + std::to_string(limits.max_modal_nodes) +
                    " free nodes (its lowest mode is solved for at load)",
                free_nodes);
  const LowestMode mode = lowest_elastic_mode(*model, b);
  if (!mode.ok) check.fail("damping_ratio", mode.error);
  const double w1 = mode.omega_rad_per_s;
  const double c = model->settings.environment_damping_per_s;
  const double beta = (2.0 * zeta - c / w1) / w1;
  if (beta < 0.0) {
    std::ostringstream m;
    m << "environment_damping " << c << " 1/s alone gives the lowest mode (omega_1 = " << w1
      << " rad/s) a ratio c/(2 omega_1) = " << c / (2.0 * w1) << ", above the requested, got "
      << zeta;
    check.fail("damping_ratio", m.str());
  }
  for (int s = body.first_spring; s < body.first_spring + body.spring_count; ++s) {
    model->springs.damping[s] = beta * model->springs.stiffness[s];
  }
  body.lowest_omega_rad_per_s = w1;
}

}  // namespace

std::string Scene::where(const std::string& key) const {
  auto it = key_lines.find(key);
  if (it == key_lines.end()) return source + ": ";
  return source + ":" + std::to_string(it->second) + ": ";
}

namespace {

// The body's own keys: a unique name, a finite origin and velocity, the spring families.
void check_body_spec(const BodySpec& spec, const Checker& check, std::set<std::string>* names) {
  if (spec.name.empty()) check.fail("name", "missing: every body needs a name");
  if (!names->insert(spec.name).second)
    check.fail("name", "duplicate body name '" + spec.name + "'");
  check.finite(spec.origin_m, "origin");
  check.finite(spec.initial_velocity_m_per_s, "velocity");
  check.non_negative(spec.body_tear_strain, "tear_strain", "(strain)");
  check.family(spec.edges, "edges");
  check.family(spec.shear, "shear");
  check.family(spec.bend, "bend");
  check.family(spec.face_diagonals, "face_diagonals");
  check.family(spec.space_diagonals, "space_diagonals");
}

// What a built body's finite keys can still make non-finite. Origin + size, or a squared
// distance in a rest length, overflows for sizes near 1e308 (found by fuzz/fuzz_scene.cpp: cube
// size [0.21e308, 0.1, 0.2] gave infinite face-diagonal rest lengths, then NaN forces); a
// positive node mass can be too small to invert: 1 / m is +inf below ~5.6e-309 kg (found by
// fuzz/fuzz_scene.cpp: node_mass 0.011e-320, a denormal, passed "> 0").
void check_body_values(const BodySpec& spec, const BodyBuilder& bb, const Body& body,
                       const Model& model, const Checker& check) {
  const char* extent = spec.type == BodyType::kRope     ? "end"
                       : spec.type == BodyType::kCustom ? "nodes"
                       : spec.type == BodyType::kMesh   ? "scale"
                                                        : "size";
  for (const Eigen::Vector3d& x : bb.positions) {
    if (!x.allFinite()) check.fail(extent, "node positions overflow (not finite)");
  }
  for (int k = body.first_spring; k < model.spring_count(); ++k) {
    if (!std::isfinite(model.springs.rest_length[k])) {
      check.fail(extent, "spring rest lengths overflow (not finite)");
    }
  }
  const char* mass_key = spec.node_mass_kg ? "node_mass" : spec.mass_kg ? "mass" : "density";
  for (int n = body.first_node; n < model.node_count(); ++n) {
    if (!std::isfinite(model.inv_mass[n])) {
      std::ostringstream m;
      m << "node mass " << model.mass[n] << " kg is too small (1 / m is not finite)";
      check.fail(mass_key, m.str());
    }
  }
}

// The scene's obstacles: unique names, finite shapes, unit plane normals, positive radii, friction
// in its range (check_friction).
void add_obstacles(const Scene& scene, Model* model) {
  std::set<std::string> obstacle_names;
  for (std::size_t k = 0; k < scene.obstacles.size(); ++k) {
    Obstacle o = scene.obstacles[k];
    const std::string path = "obstacles[" + std::to_string(k) + "]";
    auto fail = [&](const std::string& key, const std::string& what) {
      throw SceneError(scene.where(path + "." + key) + path + "." + key + ": " + what);
    };
    if (o.name.empty()) fail("name", "missing: every obstacle needs a name");
    if (!obstacle_names.insert(o.name).second)
      fail("name", "duplicate obstacle name '" + o.name + "'");
    if (!o.point.allFinite() || !o.end.allFinite() || !o.normal.allFinite()) {
      fail(o.type == ObstacleType::kPlane ? "point" : "radius", "must be finite");
    }
    if (o.type == ObstacleType::kPlane) {
      if (o.normal.norm() < 1e-12) fail("normal", "must not be zero");
      // A triangle's deepest point in a half-space is one of its corners: the node test finds it.
      if (o.surface)
        fail("surface", "a plane meets a triangle first at a corner node, which every obstacle "
                        "stops; surface is for spheres and capsules, got true");
      o.normal.normalize();
    } else if (!(std::isfinite(o.radius_m) && o.radius_m > 0.0)) {
      std::ostringstream m;
      m << "must be > 0 m, got " << o.radius_m;
      fail("radius", m.str());
    }
    if (Status st = check_friction(o.friction_static, o.friction_kinetic); !st)
      throw SceneError(scene.where(path + ".friction") + path + "." + st.message);
    model->obstacles.push_back(o);
  }
}

// contact: a thickness the springs can represent (a node at rest must not touch its neighbours'
// triangles: at most half the smallest rest length), friction in its range.
void check_body_contact(const Scene& scene, const Model& model) {
  const BodyContact& c = model.settings.contact;
  if (!c.active()) return;
  auto fail = [&](const std::string& key, const std::string& what) {
    throw SceneError(scene.where(key) + key + ": " + what);
  };
  std::ostringstream got;
  got << c.thickness_m;
  if (!std::isfinite(c.thickness_m) || c.thickness_m <= 0.0)
    fail("contact.thickness", "must be > 0 m and finite, got " + got.str());
  double shortest = std::numeric_limits<double>::infinity();
  for (double l : model.springs.rest_length) shortest = std::min(shortest, l);
  if (c.thickness_m > 0.5 * shortest) {
    std::ostringstream m;
    m << "must be at most half the smallest rest length (" << 0.5 * shortest << " m), got "
      << c.thickness_m << " m";
    fail("contact.thickness", m.str());
  }
  if (Status st = check_friction(c.friction_static, c.friction_kinetic); !st)
    throw SceneError(scene.where("contact.friction") + "contact." + st.message);
}

}  // namespace

Model build_model(const Scene& scene, const SceneLimits& limits) {
  Status s = scene.settings.validate();
  if (!s) {
    const std::string key = s.message.substr(0, s.message.find(':'));
    throw SceneError(scene.where(key) + s.message);
  }
  if (scene.bodies.empty()) throw SceneError(scene.where("bodies") + "bodies: no body declared");
  Model model;
  model.settings = scene.settings;
  std::vector<Eigen::Vector3d> positions;
  std::vector<Eigen::Vector3d> velocities;
  std::set<std::string> names;
  for (std::size_t b = 0; b < scene.bodies.size(); ++b) {
    const BodySpec& spec = scene.bodies[b];
    Checker check(scene, static_cast<int>(b));
    check_body_spec(spec, check, &names);

    Body body;
    body.name = spec.name;
    body.type = spec.type;
    body.first_node = model.node_count();
    body.first_spring = model.spring_count();
    body.first_triangle = static_cast<int>(model.triangles.size());
    BodyBuilder bb{model, body.first_node, {}};
    switch (spec.type) {
      case BodyType::kCloth: build_cloth(spec, bb, body, check, limits); break;
      case BodyType::kCube: build_cube(spec, bb, body, check, limits); break;
      case BodyType::kRope: build_rope(spec, bb, body, check, limits); break;
      case BodyType::kCustom: build_custom(spec, bb, check, limits); break;
      case BodyType::kMesh: build_mesh(scene, spec, bb, check, limits); break;
    }
    body.node_count = model.node_count() - body.first_node;
    check_body_values(spec, bb, body, model, check);
    positions.insert(positions.end(), bb.positions.begin(), bb.positions.end());
    body.spring_count = model.spring_count() - body.first_spring;
    body.triangle_count = static_cast<int>(model.triangles.size()) - body.first_triangle;
    for (int k = 0; k < body.node_count; ++k) {
      Eigen::Vector3d v = spec.initial_velocity_m_per_s;
      if (!spec.custom_velocities.empty()) v += spec.custom_velocities[k];
      velocities.push_back(v);
    }
    model.initially_pinned.resize(model.node_count(), 0);
    for (std::size_t k = 0; k < spec.pinned.size(); ++k) {
      const int p = spec.pinned[k];
      check.require(p >= 0 && p < body.node_count, "pinned[" + std::to_string(k) + "]",
                    "node index out of range 0.." + std::to_string(body.node_count - 1), p);
      model.initially_pinned[body.first_node + p] = 1;
    }
    model.bodies.push_back(body);
  }
  add_obstacles(scene, &model);
  check_body_contact(scene, model);
  for (double t : model.springs.tear_length)
    model.has_tearing = model.has_tearing || std::isfinite(t);
  const int n = model.node_count();
  model.initial_positions.resize(3, n);
  model.initial_velocities.resize(3, n);
  for (int k = 0; k < n; ++k) {
    model.initial_positions.col(k) = positions[k];
    model.initial_velocities.col(k) = velocities[k];
  }
  // Damping matched to the lowest mode needs the whole body: masses, springs, pins, positions.
  for (std::size_t b = 0; b < scene.bodies.size(); ++b) {
    if (scene.bodies[b].damping_ratio)
      apply_damping_ratio(scene, static_cast<int>(b), limits, &model);
  }
  return model;
}

}  // namespace mass_spring_sim
