// Mesh files for `type: mesh` bodies: a triangle surface (Wavefront OBJ) or a tetrahedral mesh
// (TetGen .node/.ele). Plain readers; the builder (builders.cpp, build_mesh) turns a mesh into
// nodes, springs and surface triangles.
//
// Errors throw SceneError naming the file as given, the line and what is wrong:
//   "blob.ele:7: tetrahedron 5: node 12 out of range 1..10"
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace mass_spring_sim {

struct Mesh {
  std::vector<Eigen::Vector3d> vertices;         // [m, before the body's scale], shape V
  std::vector<int> vertex_line;                  // line of each vertex in its file, shape V
  std::vector<std::array<int, 3>> triangles;     // OBJ faces (fans of polygons) or the boundary
                                                 // faces of the tetrahedra, wound outward; 0-based
  std::vector<std::array<int, 4>> tetrahedra;    // empty for a surface; 0-based
  std::string vertex_file;                       // file of the vertices (for messages)
};

// Reads counts no larger than `max_vertices` / `max_elements` (else an error naming the limit),
// so a header or file cannot make the reader allocate without bound.
struct MeshLimits {
  std::int64_t max_vertices = 1000000;
  std::int64_t max_elements = 5000000;
};

// OBJ: `v x y z`, `f a b c ...` (indices 1-based or negative = relative; `a/t/n` forms; a
// polygon becomes a fan of triangles). vt, vn, vp, o, g, s, l, p, usemtl and mtllib are ignored;
// any other statement is an error. `path` is opened as given, `name` is used in messages.
Mesh load_obj(const std::string& path, const std::string& name, const MeshLimits& limits);

// TetGen: `stem.node` (points, numbered from 0 or 1, optional attributes and boundary marker) and
// `stem.ele` (4-node tetrahedra, optional region attribute); `#` starts a comment. Boundary
// triangles are the faces that belong to one tetrahedron only, wound so their normal points
// out of it.
Mesh load_tetgen(const std::string& stem_path, const std::string& stem_name,
                 const MeshLimits& limits);

}  // namespace mass_spring_sim
