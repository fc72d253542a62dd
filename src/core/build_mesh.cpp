// Mesh bodies: a .obj surface or a TetGen .node/.ele pair (mesh_io.h) as nodes, edge springs,
// optional bend springs and surface triangles, by material or by given stiffness.
#include <Eigen/Geometry>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <set>
#include <utility>

#include "body_builder.h"
#include "mesh_io.h"

namespace mass_spring_sim {
namespace building {

namespace {

// The mesh file of `spec`, read within what the scene may still hold (a large file fails while
// it is being read). Only files inside the scene's own directory: a scene (or a ~load_scene
// request) must not make the loader read, and quote in its errors, files elsewhere.
Mesh read_mesh(const Scene& scene, const BodySpec& spec, const BodyBuilder& bb,
               const Checker& check, const SceneLimits& limits) {
  if (spec.mesh_file.empty()) check.fail("file", "must name a .obj, .node or .ele file");
  check.positive(spec.mesh_scale, "scale", "(factor)");
  const std::string& name = spec.mesh_file;
  // No absolute path, no "..".
  if (name.front() == '/' || name == ".." || name.rfind("../", 0) == 0 ||
      name.find("/../") != std::string::npos ||
      (name.size() >= 3 && name.compare(name.size() - 3, 3, "/..") == 0)) {
    check.fail("file", "must be a path inside the scene file's directory (relative, without "
                       "'..'), got '" + name + "'");
  }
  const std::string path = scene.directory.empty() ? name : scene.directory + "/" + name;
  std::string lower = name;
  std::transform(lower.begin(), lower.end(), lower.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  auto ends_with = [&lower](const std::string& e) {
    return lower.size() >= e.size() && lower.compare(lower.size() - e.size(), e.size(), e) == 0;
  };
  const bool obj = ends_with(".obj");
  if (!obj && !ends_with(".node") && !ends_with(".ele")) {
    check.fail("file", "expected a .obj, .node or .ele file, got '" + name + "'");
  }
  constexpr double kIntMax = static_cast<double>(std::numeric_limits<int>::max());
  MeshLimits ml;
  ml.max_vertices = static_cast<std::int64_t>(std::max(
      0.0, std::min(static_cast<double>(limits.max_nodes), kIntMax) - bb.model.node_count()));
  ml.max_elements = std::min<std::int64_t>(limits.max_springs, std::numeric_limits<int>::max());
  Mesh mesh;
  try {
    if (obj) {
      mesh = load_obj(path, name, ml);
    } else {
      const auto dot = name.find_last_of('.');
      mesh =
          load_tetgen(path.substr(0, path.size() - (name.size() - dot)), name.substr(0, dot), ml);
    }
  } catch (const SceneError& e) {
    check.fail("file", e.what());
  }
  return mesh;
}

// The element measure (V_T of the tetrahedra, else A_T of the triangles) summed per unique edge,
// and each node's lumping share (V_T / 4, A_T / 3 of each element at it).
void element_measures(const Mesh& mesh, const std::vector<Eigen::Vector3d>& x,
                      std::map<std::pair<int, int>, double>* edges, std::vector<double>* share) {
  auto add_edge = [edges](int a, int b, double measure) {
    (*edges)[{std::min(a, b), std::max(a, b)}] += measure;
  };
  if (!mesh.tetrahedra.empty()) {
    for (const auto& t : mesh.tetrahedra) {
      const double volume =
          std::abs((x[t[1]] - x[t[0]]).cross(x[t[2]] - x[t[0]]).dot(x[t[3]] - x[t[0]])) / 6.0;
      for (int a = 0; a < 4; ++a) {
        (*share)[t[a]] += volume / 4.0;
        for (int b = a + 1; b < 4; ++b) add_edge(t[a], t[b], volume);
      }
    }
    return;
  }
  for (const auto& t : mesh.triangles) {
    const double area = 0.5 * (x[t[1]] - x[t[0]]).cross(x[t[2]] - x[t[0]]).norm();
    for (int a = 0; a < 3; ++a) {
      (*share)[t[a]] += area / 3.0;
      add_edge(t[a], t[(a + 1) % 3], area);
    }
  }
}

// Bending (surfaces): across every edge shared by exactly two triangles, a spring between the
// two vertices opposite it, unless they are already joined by an edge spring.
std::vector<std::pair<int, int>> bend_pairs(const Mesh& mesh,
                                            const std::map<std::pair<int, int>, double>& edges) {
  std::map<std::pair<int, int>, std::vector<int>> opposite;
  for (const auto& t : mesh.triangles) {
    for (int a = 0; a < 3; ++a) {
      const int i = t[a], j = t[(a + 1) % 3];
      opposite[{std::min(i, j), std::max(i, j)}].push_back(t[(a + 2) % 3]);
    }
  }
  std::vector<std::pair<int, int>> bends;
  std::set<std::pair<int, int>> seen;
  for (const auto& kv : opposite) {
    if (kv.second.size() != 2) continue;  // a border or non-manifold edge
    const std::pair<int, int> p{std::min(kv.second[0], kv.second[1]),
                                std::max(kv.second[0], kv.second[1])};
    if (p.first == p.second || edges.count(p) || !seen.insert(p).second) continue;
    bends.push_back(p);
  }
  return bends;
}

// Node masses: density x share with a material and a density, else the body's mass spread by
// share (mass) or node_mass each.
std::vector<double> mesh_masses(const BodySpec& spec, const std::vector<double>& share,
                                bool material, bool tets, const Checker& check) {
  const int nv = static_cast<int>(share.size());
  double total_share = 0.0;
  for (double w : share) total_share += w;
  std::vector<double> m(nv);
  if (material && spec.density_kg_per_m3) {
    const double per_share = *spec.density_kg_per_m3 * (tets ? 1.0 : *spec.thickness_m);
    for (int v = 0; v < nv; ++v) m[v] = per_share * share[v];
  } else {
    const double node = node_mass(spec, nv, check);  // checks mass / node_mass
    for (int v = 0; v < nv; ++v) {
      m[v] = spec.mass_kg ? *spec.mass_kg * share[v] / total_share : node;
    }
  }
  return m;
}

}  // namespace

// A mesh body (scene key `file`): nodes at the file's vertices, one spring per unique element
// edge, the surface triangles of the file (OBJ) or the boundary faces of the tetrahedra.
//
// Lumped masses: each triangle gives a third of its area A_T, each tetrahedron a quarter of its
// volume V_T to its corners; `mass` is spread in proportion to these shares, `density` gives
// rho V_T / 4 (tetrahedra) or rho t A_T / 3 (surfaces, with `thickness` t).
//
// Materials, our own Cauchy-Born derivation for unstructured meshes: an edge e of length l in
// the elements T gets k_e = E sum_T V_T / l^2 (tetrahedra), or k_e = E t sum_T A_T / l^2
// (triangles). Each element's springs then store, under a uniform strain eps,
// 1/2 E V_T sum_e (n_e.eps.n_e)^2 (n_e: the edge directions); averaged over the orientations of
// the element, sum_e n_i n_j n_k n_l over its 6 (3) edges is 6/15 (3/8) times
// (d_ij d_kl + d_ik d_jl + d_il d_jk), i.e. Lame constants lambda = mu = 2/5 E (plane:
// 3/8 E t), which is an isotropic solid of modulus E and Poisson's ratio 1/4 (a membrane of
// modulus E t and ratio 1/3; for an equilateral triangle k = sqrt(3)/4 E t, as Lloyd, Szekely
// and Harders, IEEE TVCG 13(5), 2007, find). Exact on average over a mesh of well-spread
// element orientations; a structured mesh whose elements share one orientation is anisotropic
// and deviates (the shipped block: README, "Meshes"). Other Poisson's ratios are refused.
void build_mesh(const Scene& scene, const BodySpec& spec, BodyBuilder& bb, const Checker& check,
                const SceneLimits& limits) {
  const Mesh mesh = read_mesh(scene, spec, bb, check, limits);
  const std::string& name = spec.mesh_file;
  const bool tets = !mesh.tetrahedra.empty();
  const bool material = spec.youngs_modulus_pa.has_value();
  if (material) {
    check_material(spec, check, tets ? 0.25 : 1.0 / 3.0, tets ? "1/4" : "1/3",
                   tets ? "a tetrahedral spring mesh" : "a triangle spring mesh",
                   spec.edges.enabled);
    if (!tets) {
      if (!spec.thickness_m) {
        check.fail("thickness", "missing: a material surface mesh needs a thickness (m)");
      }
      check.positive(*spec.thickness_m, "thickness", "m");
    }
  } else if (spec.density_kg_per_m3) {
    check.fail("density", "needs a material (youngs_modulus), or give mass");
  }
  check.require(spec.edges.enabled || material, "stiffness",
                "missing: mesh springs need a stiffness", "none");
  const int nv = static_cast<int>(mesh.vertices.size());
  std::vector<Eigen::Vector3d> x(nv);
  for (int v = 0; v < nv; ++v) x[v] = spec.origin_m + spec.mesh_scale * mesh.vertices[v];
  std::map<std::pair<int, int>, double> edges;
  std::vector<double> share(nv, 0.0);
  element_measures(mesh, x, &edges, &share);
  for (int v = 0; v < nv; ++v) {
    if (!(share[v] > 0.0)) {
      check.fail("file", mesh.vertex_file + ":" + std::to_string(mesh.vertex_line[v]) +
                             ": vertex " + std::to_string(v) + " belongs to no " +
                             (tets ? "tetrahedron" : "face") + " (it would have no mass)");
    }
  }
  std::vector<std::pair<int, int>> bends;
  if (spec.bend.enabled) {
    if (tets) check.fail("bend", "bending springs are for surface meshes (.obj), not tetrahedra");
    bends = bend_pairs(mesh, edges);
  }
  check_size(bb.model, limits, check, "file", name, nv,
             static_cast<double>(edges.size() + bends.size()));
  const std::vector<double> m = mesh_masses(spec, share, material, tets, check);
  for (int v = 0; v < nv; ++v) {
    if (!(std::isfinite(m[v]) && m[v] > 0.0)) check.fail("mass", "gives a node no positive mass");
    bb.add_node(x[v], m[v]);
  }
  const double material_factor =
      material ? *spec.youngs_modulus_pa * (tets ? 1.0 : *spec.thickness_m) : 0.0;
  for (const auto& kv : edges) {
    SpringParams p = spec.edges;
    if (material) {
      const double l = (x[kv.first.first] - x[kv.first.second]).norm();
      p.stiffness_n_per_m = material_factor * kv.second / (l * l);
    }
    bb.add_spring(kv.first.first, kv.first.second, p, SpringFamily::kEdge);
  }
  for (const auto& p : bends) bb.add_spring(p.first, p.second, spec.bend, SpringFamily::kBend);
  for (const auto& t : mesh.triangles) bb.add_triangle(t[0], t[1], t[2]);
}

}  // namespace building
}  // namespace mass_spring_sim
