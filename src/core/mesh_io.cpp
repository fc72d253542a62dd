#include "mesh_io.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "mass_spring_sim/core/scene.h"

namespace mass_spring_sim {

namespace {

// Reads a text file line by line, splitting each into tokens ('#' to the end of a line is a
// comment) and naming the file and the line in every error.
class LineReader {
 public:
  LineReader(const std::string& path, const std::string& name) : name_(name) {
    // Regular files only: a device (/dev/zero) would be read without end.
    std::error_code ec;
    if (!std::filesystem::is_regular_file(path, ec)) {
      throw SceneError(name + ": cannot open mesh file (no such regular file)");
    }
    in_.open(path, std::ios::binary);
    if (!in_) throw SceneError(name + ": cannot open mesh file");
  }
  // Next line with at least one token; false at the end of the file.
  bool next(std::vector<std::string>* tokens) {
    std::string line;
    while (std::getline(in_, line)) {
      ++line_;
      const auto hash = line.find('#');
      if (hash != std::string::npos) line.resize(hash);
      std::istringstream split(line);
      tokens->clear();
      for (std::string t; split >> t;) tokens->push_back(t);
      if (!tokens->empty()) return true;
    }
    if (in_.bad()) fail("cannot read mesh file");
    return false;
  }
  [[noreturn]] void fail(const std::string& what) const {
    throw SceneError(name_ + ":" + std::to_string(line_) + ": " + what);
  }
  double number(const std::string& token, const std::string& what) const {
    char* end = nullptr;
    errno = 0;
    const double v = std::strtod(token.c_str(), &end);
    if (end == token.c_str() || *end != '\0' || !std::isfinite(v) || errno == ERANGE) {
      fail(what + ": expected a finite number, got '" + token + "'");
    }
    return v;
  }
  long integer(const std::string& token, const std::string& what) const {
    char* end = nullptr;
    errno = 0;
    const long v = std::strtol(token.c_str(), &end, 10);
    if (end == token.c_str() || *end != '\0' || errno == ERANGE) {
      fail(what + ": expected an integer, got '" + token + "'");
    }
    return v;
  }
  int line() const { return line_; }

 private:
  std::ifstream in_;
  std::string name_;
  int line_ = 0;
};

std::string range(long first, long last) {
  return std::to_string(first) + ".." + std::to_string(last);
}

}  // namespace

Mesh load_obj(const std::string& path, const std::string& name, const MeshLimits& limits) {
  LineReader r(path, name);
  Mesh mesh;
  mesh.vertex_file = name;
  std::vector<std::string> tok;
  std::int64_t faces = 0;
  while (r.next(&tok)) {
    const std::string& key = tok[0];
    if (key == "v") {
      if (tok.size() != 4 && tok.size() != 5) {
        r.fail("vertex: expected 'v x y z', got " + std::to_string(tok.size() - 1) + " values");
      }
      if (static_cast<std::int64_t>(mesh.vertices.size()) >= limits.max_vertices) {
        r.fail("more than " + std::to_string(limits.max_vertices) + " vertices (scene limit)");
      }
      const std::string what = "vertex " + std::to_string(mesh.vertices.size() + 1);
      mesh.vertices.emplace_back(r.number(tok[1], what), r.number(tok[2], what),
                                 r.number(tok[3], what));
      mesh.vertex_line.push_back(r.line());
    } else if (key == "f") {
      ++faces;
      const std::string what = "face " + std::to_string(faces);
      if (tok.size() < 4) r.fail(what + ": needs at least 3 vertices");
      std::vector<int> idx;
      const long count = static_cast<long>(mesh.vertices.size());
      for (std::size_t k = 1; k < tok.size(); ++k) {
        // `a`, `a/t`, `a//n`, `a/t/n`: the vertex is the part before the first slash.
        const std::string v = tok[k].substr(0, tok[k].find('/'));
        long i = r.integer(v, what);
        if (i < 0) i += count + 1;  // relative: -1 is the last vertex read so far
        if (i < 1 || i > count) {
          r.fail(what + ": vertex " + v + " out of range " +
                 (count > 0 ? range(1, count) : std::string("(no vertex before this line)")));
        }
        idx.push_back(static_cast<int>(i - 1));
      }
      for (std::size_t k = 1; k + 1 < idx.size(); ++k) {  // fan around the first vertex
        const std::array<int, 3> t{{idx[0], idx[k], idx[k + 1]}};
        if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) {
          r.fail(what + ": repeats a vertex (degenerate triangle)");
        }
        const Eigen::Vector3d n = (mesh.vertices[t[1]] - mesh.vertices[t[0]])
                                      .cross(mesh.vertices[t[2]] - mesh.vertices[t[0]]);
        if (!(n.norm() > 0.0)) r.fail(what + ": has zero area (collinear vertices)");
        if (static_cast<std::int64_t>(mesh.triangles.size()) >= limits.max_elements) {
          r.fail("more than " + std::to_string(limits.max_elements) + " triangles (scene limit)");
        }
        mesh.triangles.push_back(t);
      }
    } else if (key == "vt" || key == "vn" || key == "vp" || key == "o" || key == "g" ||
               key == "s" || key == "l" || key == "p" || key == "usemtl" || key == "mtllib") {
      continue;  // texture, normals, groups, materials: not needed for springs
    } else {
      r.fail("unknown OBJ statement '" + key + "'");
    }
  }
  if (mesh.triangles.empty()) throw SceneError(name + ": no face (f) in the mesh file");
  return mesh;
}

namespace {

// The .node file: vertices of `mesh` (and the line each is on); returns the first index, 0 or 1.
int read_tetgen_nodes(const std::string& path, const std::string& node_name,
                      const MeshLimits& limits, Mesh* out) {
  Mesh& mesh = *out;
  int first_index = 0;
  LineReader r(path, node_name);
  std::vector<std::string> tok;
  if (!r.next(&tok)) r.fail("empty file: expected '<points> 3 <attributes> <markers>'");
  if (tok.size() < 2 || tok.size() > 4) {
    r.fail("header: expected '<points> 3 <attributes> <markers>'");
  }
  const long points = r.integer(tok[0], "header: point count");
  const long dim = r.integer(tok[1], "header: dimension");
  const long attributes = tok.size() > 2 ? r.integer(tok[2], "header: attributes") : 0;
  const long markers = tok.size() > 3 ? r.integer(tok[3], "header: boundary markers") : 0;
  if (dim != 3) r.fail("header: dimension must be 3, got " + tok[1]);
  if (points < 4) r.fail("header: a tetrahedral mesh needs at least 4 points, got " + tok[0]);
  if (points > limits.max_vertices) {
    r.fail("header: " + tok[0] + " points, more than the scene limit " +
           std::to_string(limits.max_vertices));
  }
  if (attributes < 0 || attributes > 1000) r.fail("header: bad attribute count " + tok[2]);
  if (markers != 0 && markers != 1)
    r.fail("header: boundary markers must be 0 or 1, got " + tok[3]);
  const std::size_t width = static_cast<std::size_t>(4 + attributes + markers);
  for (long p = 0; p < points; ++p) {
    if (!r.next(&tok))
      r.fail("ends after " + std::to_string(p) + " of " + std::to_string(points) + " points");
    if (tok.size() != width) {
      r.fail("point: expected " + std::to_string(width) + " values (index x y z" +
             (attributes ? " attributes" : "") + (markers ? " marker" : "") + "), got " +
             std::to_string(tok.size()));
    }
    const long index = r.integer(tok[0], "point index");
    if (p == 0) {
      if (index != 0 && index != 1)
        r.fail("the first point must be numbered 0 or 1, got " + tok[0]);
      first_index = static_cast<int>(index);
    }
    if (index != first_index + p) {
      r.fail("point numbered " + tok[0] + ", expected " + std::to_string(first_index + p));
    }
    const std::string what = "point " + tok[0];
    mesh.vertices.emplace_back(r.number(tok[1], what), r.number(tok[2], what),
                               r.number(tok[3], what));
    mesh.vertex_line.push_back(r.line());
  }
  if (r.next(&tok))
    r.fail("more lines than the " + std::to_string(points) + " points of the header");
  return first_index;
}

// The .ele file: tetrahedra of `mesh` over its vertices, numbered from `first_index`.
void read_tetgen_elements(const std::string& path, const std::string& ele_name,
                          const MeshLimits& limits, int first_index, Mesh* out) {
  Mesh& mesh = *out;
  const long count = static_cast<long>(mesh.vertices.size());
  LineReader r(path, ele_name);
  std::vector<std::string> tok;
  if (!r.next(&tok)) r.fail("empty file: expected '<tetrahedra> 4 <attributes>'");
  if (tok.size() < 2 || tok.size() > 3) r.fail("header: expected '<tetrahedra> 4 <attributes>'");
  const long tets = r.integer(tok[0], "header: tetrahedron count");
  const long corners = r.integer(tok[1], "header: nodes per tetrahedron");
  const long attributes = tok.size() > 2 ? r.integer(tok[2], "header: attributes") : 0;
  if (corners != 4) r.fail("header: only 4-node tetrahedra are supported, got " + tok[1]);
  if (tets < 1) r.fail("header: needs at least one tetrahedron, got " + tok[0]);
  if (tets > limits.max_elements) {
    r.fail("header: " + tok[0] + " tetrahedra, more than the scene limit " +
           std::to_string(limits.max_elements));
  }
  if (attributes < 0 || attributes > 1000) r.fail("header: bad attribute count " + tok[2]);
  const std::size_t width = static_cast<std::size_t>(5 + attributes);
  for (long e = 0; e < tets; ++e) {
    if (!r.next(&tok)) {
      r.fail("ends after " + std::to_string(e) + " of " + std::to_string(tets) + " tetrahedra");
    }
    const std::string what = "tetrahedron " + tok[0];
    if (tok.size() != width) {
      r.fail(what + ": expected " + std::to_string(width) + " values (index n1 n2 n3 n4" +
             (attributes ? " attributes" : "") + "), got " + std::to_string(tok.size()));
    }
    r.integer(tok[0], "tetrahedron index");
    std::array<int, 4> t{};
    for (int c = 0; c < 4; ++c) {
      const long n = r.integer(tok[1 + c], what);
      if (n < first_index || n >= first_index + count) {
        r.fail(what + ": node " + tok[1 + c] + " out of range " +
               range(first_index, first_index + count - 1));
      }
      t[c] = static_cast<int>(n - first_index);
    }
    const Eigen::Vector3d& a = mesh.vertices[t[0]];
    const double volume6 = (mesh.vertices[t[1]] - a)
                               .cross(mesh.vertices[t[2]] - a)
                               .dot(mesh.vertices[t[3]] - a);
    if (!(std::abs(volume6) > 0.0)) r.fail(what + ": has zero volume (flat or repeated nodes)");
    mesh.tetrahedra.push_back(t);
  }
  if (r.next(&tok)) {
    r.fail("more lines than the " + std::to_string(tets) + " tetrahedra of the header");
  }
}

// Boundary: faces used by exactly one tetrahedron, wound with the normal away from the
// tetrahedron's fourth node.
void add_boundary_faces(Mesh* out) {
  Mesh& mesh = *out;
  std::map<std::array<int, 3>, std::pair<int, std::array<int, 3>>> faces;  // sorted -> (uses, face)
  for (const auto& t : mesh.tetrahedra) {
    for (int o = 0; o < 4; ++o) {
      std::array<int, 3> f{{t[(o + 1) % 4], t[(o + 2) % 4], t[(o + 3) % 4]}};
      const Eigen::Vector3d& a = mesh.vertices[f[0]];
      const Eigen::Vector3d n = (mesh.vertices[f[1]] - a).cross(mesh.vertices[f[2]] - a);
      if (n.dot(mesh.vertices[t[o]] - a) > 0.0) std::swap(f[1], f[2]);
      std::array<int, 3> key = f;
      std::sort(key.begin(), key.end());
      auto& entry = faces[key];
      if (entry.first++ == 0) entry.second = f;
    }
  }
  // In the order of the sorted node triples: the same files give the same triangles.
  for (const auto& kv : faces) {
    if (kv.second.first == 1) mesh.triangles.push_back(kv.second.second);
  }
}

}  // namespace

Mesh load_tetgen(const std::string& stem_path, const std::string& stem_name,
                 const MeshLimits& limits) {
  Mesh mesh;
  const std::string node_name = stem_name + ".node";
  mesh.vertex_file = node_name;
  const int first_index = read_tetgen_nodes(stem_path + ".node", node_name, limits, &mesh);
  read_tetgen_elements(stem_path + ".ele", stem_name + ".ele", limits, first_index, &mesh);
  add_boundary_faces(&mesh);
  return mesh;
}

}  // namespace mass_spring_sim
