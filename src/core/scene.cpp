// The YAML scene loader. It only reads and type-checks: values are range-checked once, in
// build_model(), which names the line recorded here.
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>

#include "mass_spring_sim/core/scene.h"

namespace mass_spring_sim {

namespace {

class Reader {
 public:
  explicit Reader(Scene& scene) : scene_(scene) {}

  [[noreturn]] void fail(const std::string& path, const YAML::Node& node,
                         const std::string& what) const {
    std::ostringstream m;
    m << scene_.source;
    if (node.IsDefined() && node.Mark().line >= 0) m << ":" << node.Mark().line + 1;
    m << ": " << path << ": " << what;
    throw SceneError(m.str());
  }

  void mark(const std::string& path, const YAML::Node& node) {
    if (node.Mark().line >= 0) scene_.key_lines[path] = node.Mark().line + 1;
  }

  static std::string text(const YAML::Node& node) {
    if (node.IsScalar()) return "'" + node.Scalar() + "'";
    if (node.IsSequence()) return "a list";
    if (node.IsMap()) return "a map";
    return "nothing";
  }

  // Every key of `map` must be one of `allowed`: a misspelt key is an error, not a silent default.
  void only_keys(const YAML::Node& map, const std::string& path,
                 std::initializer_list<const char*> allowed) {
    for (const auto& kv : map) {
      const std::string key = kv.first.Scalar();
      bool ok = false;
      for (const char* a : allowed) ok = ok || key == a;
      if (!ok) {
        std::string list;
        for (const char* a : allowed) list += std::string(list.empty() ? "" : ", ") + a;
        fail(path.empty() ? key : path + "." + key, kv.first,
             "unknown key (expected one of: " + list + ")");
      }
    }
  }

  double number(const YAML::Node& node, const std::string& path) {
    mark(path, node);
    if (!node.IsScalar()) fail(path, node, "expected a number, got " + text(node));
    try {
      return node.as<double>();
    } catch (const YAML::Exception&) {
      fail(path, node, "expected a number, got " + text(node));
    }
  }

  int integer(const YAML::Node& node, const std::string& path) {
    const double v = number(node, path);
    if (!std::isfinite(v) || v != std::floor(v) || std::abs(v) > 1e9) {
      fail(path, node, "expected an integer, got " + text(node));
    }
    return static_cast<int>(v);
  }

  std::string string(const YAML::Node& node, const std::string& path) {
    mark(path, node);
    if (!node.IsScalar()) fail(path, node, "expected a string, got " + text(node));
    return node.Scalar();
  }

  bool boolean(const YAML::Node& node, const std::string& path) {
    mark(path, node);
    try {
      if (node.IsScalar()) return node.as<bool>();
    } catch (const YAML::Exception&) {
    }
    fail(path, node, "expected true or false, got " + text(node));
  }

  std::vector<double> numbers(const YAML::Node& node, const std::string& path, std::size_t n) {
    mark(path, node);
    if (!node.IsSequence() || (n > 0 && node.size() != n)) {
      fail(path, node,
           "expected a list of " + std::to_string(n) + " numbers, got " + text(node) +
               (node.IsSequence() ? " of " + std::to_string(node.size()) : ""));
    }
    std::vector<double> out;
    for (std::size_t k = 0; k < node.size(); ++k) {
      out.push_back(number(node[k], path + "[" + std::to_string(k) + "]"));
    }
    return out;
  }

  Eigen::Vector3d vec3(const YAML::Node& node, const std::string& path) {
    const auto v = numbers(node, path, 3);
    return Eigen::Vector3d(v[0], v[1], v[2]);
  }

  std::vector<int> integers(const YAML::Node& node, const std::string& path) {
    mark(path, node);
    if (!node.IsSequence()) fail(path, node, "expected a list of integers, got " + text(node));
    std::vector<int> out;
    for (std::size_t k = 0; k < node.size(); ++k) {
      out.push_back(integer(node[k], path + "[" + std::to_string(k) + "]"));
    }
    return out;
  }

  // A spring family: `true`/`false`, or {stiffness, damping}. Missing values come from `base`.
  SpringParams family(const YAML::Node& node, const std::string& path, const SpringParams& base) {
    mark(path, node);
    SpringParams p = base;
    if (node.IsScalar()) {
      p.enabled = boolean(node, path);
      if (p.enabled && !base.enabled) {
        fail(path, node, "needs a stiffness: give {stiffness: N/m, damping: N*s/m}");
      }
      return p;
    }
    if (!node.IsMap()) fail(path, node, "expected true, false or {stiffness, damping}");
    only_keys(node, path, {"stiffness", "damping", "tear_strain"});
    p.enabled = true;
    if (node["tear_strain"]) p.tear_strain = number(node["tear_strain"], path + ".tear_strain");
    if (node["stiffness"]) {
      p.stiffness_n_per_m = number(node["stiffness"], path + ".stiffness");
    } else if (!base.enabled) {
      fail(path, node, "missing key 'stiffness' (N/m)");
    }
    if (node["damping"]) p.damping_n_s_per_m = number(node["damping"], path + ".damping");
    return p;
  }

  BodySpec body(const YAML::Node& node, const std::string& path) {
    mark(path, node);
    if (!node.IsMap()) fail(path, node, "expected a map describing a body, got " + text(node));
    BodySpec spec;
    if (!node["type"]) fail(path + ".type", node, "missing (cloth, cube, rope, custom or mesh)");
    const std::string type = string(node["type"], path + ".type");
    if (type == "cloth") {
      spec.type = BodyType::kCloth;
      only_keys(node, path,
                {"name",           "type",          "rows",      "cols",      "size",
                 "origin",         "mass",          "node_mass", "stiffness", "damping",
                 "tear_strain",    "shear",         "bend",      "pinned",    "velocity",
                 "youngs_modulus", "poisson_ratio", "thickness", "density",   "damping_ratio"});
    } else if (type == "cube") {
      spec.type = BodyType::kCube;
      only_keys(node, path,
                {"name", "type", "cells", "size", "origin", "mass", "node_mass", "stiffness",
                 "damping", "edges", "face_diagonals", "space_diagonals", "tear_strain", "pinned",
                 "velocity", "youngs_modulus", "poisson_ratio", "density", "damping_ratio"});
    } else if (type == "rope") {
      spec.type = BodyType::kRope;
      only_keys(node, path,
                {"name", "type", "nodes", "start", "end", "mass", "node_mass", "stiffness",
                 "damping", "tear_strain", "bend", "pinned", "velocity", "damping_ratio"});
    } else if (type == "custom") {
      spec.type = BodyType::kCustom;
      only_keys(node, path,
                {"name", "type", "nodes", "springs", "triangles", "velocities", "tear_strain",
                 "pinned", "velocity"});
    } else if (type == "mesh") {
      spec.type = BodyType::kMesh;
      only_keys(node, path,
                {"name", "type", "file", "scale", "origin", "mass", "node_mass", "density",
                 "stiffness", "damping", "tear_strain", "bend", "pinned", "velocity",
                 "youngs_modulus", "poisson_ratio", "thickness", "damping_ratio"});
    } else {
      fail(path + ".type", node["type"],
           "unknown body type '" + type + "' (expected cloth, cube, rope, custom or mesh)");
    }
    if (node["name"]) spec.name = string(node["name"], path + ".name");
    mark(path + ".name", node);
    if (node["origin"]) spec.origin_m = vec3(node["origin"], path + ".origin");
    if (node["velocity"])
      spec.initial_velocity_m_per_s = vec3(node["velocity"], path + ".velocity");
    if (node["mass"]) spec.mass_kg = number(node["mass"], path + ".mass");
    if (node["node_mass"]) spec.node_mass_kg = number(node["node_mass"], path + ".node_mass");
    mark(path + ".mass", node["mass"] ? node["mass"] : node);
    if (node["pinned"]) spec.pinned = integers(node["pinned"], path + ".pinned");
    // Material keys (cloth, cube), range-checked by the builders.
    if (node["youngs_modulus"]) {
      spec.youngs_modulus_pa = number(node["youngs_modulus"], path + ".youngs_modulus");
    }
    if (node["poisson_ratio"]) {
      spec.poisson_ratio = number(node["poisson_ratio"], path + ".poisson_ratio");
    }
    if (node["density"]) spec.density_kg_per_m3 = number(node["density"], path + ".density");
    if (node["thickness"]) spec.thickness_m = number(node["thickness"], path + ".thickness");
    if (node["damping_ratio"]) {
      spec.damping_ratio = number(node["damping_ratio"], path + ".damping_ratio");
    }

    SpringParams base;
    if (node["stiffness"]) {
      base.enabled = true;
      base.stiffness_n_per_m = number(node["stiffness"], path + ".stiffness");
    }
    if (node["damping"]) base.damping_n_s_per_m = number(node["damping"], path + ".damping");
    if (node["tear_strain"]) {
      base.tear_strain = number(node["tear_strain"], path + ".tear_strain");
      spec.body_tear_strain = base.tear_strain;
    }
    mark(path + ".stiffness", node["stiffness"] ? node["stiffness"] : node);

    switch (spec.type) {
      case BodyType::kCloth: {
        if (!node["rows"]) fail(path + ".rows", node, "missing (number of node rows)");
        if (!node["cols"]) fail(path + ".cols", node, "missing (number of node columns)");
        spec.rows = integer(node["rows"], path + ".rows");
        spec.cols = integer(node["cols"], path + ".cols");
        if (node["size"]) {
          const auto s = numbers(node["size"], path + ".size", 2);
          spec.cloth_size_m = Eigen::Vector2d(s[0], s[1]);
          for (int k = 0; k < 2; ++k) mark(path + ".size[" + std::to_string(k) + "]", node["size"]);
        }
        spec.edges = base;
        SpringParams off;  // shear and bend take no defaults from the edges: declared or absent
        if (node["shear"]) spec.shear = family(node["shear"], path + ".shear", off);
        if (node["bend"]) spec.bend = family(node["bend"], path + ".bend", off);
        break;
      }
      case BodyType::kCube: {
        if (!node["cells"]) fail(path + ".cells", node, "missing ([nx, ny, nz])");
        const auto c = integers(node["cells"], path + ".cells");
        if (c.size() != 3) fail(path + ".cells", node["cells"], "expected [nx, ny, nz]");
        spec.cells = {{c[0], c[1], c[2]}};
        if (node["size"]) {
          spec.cube_size_m = vec3(node["size"], path + ".size");
          for (int k = 0; k < 3; ++k) mark(path + ".size[" + std::to_string(k) + "]", node["size"]);
        }
        // Every family defaults to on with the body's stiffness and damping (paper Fig. 2).
        spec.edges = base;
        spec.face_diagonals = base;
        spec.space_diagonals = base;
        if (node["edges"]) spec.edges = family(node["edges"], path + ".edges", base);
        if (node["face_diagonals"]) {
          spec.face_diagonals = family(node["face_diagonals"], path + ".face_diagonals", base);
        }
        if (node["space_diagonals"]) {
          spec.space_diagonals = family(node["space_diagonals"], path + ".space_diagonals", base);
        }
        if (!base.enabled && !node["edges"] && !node["face_diagonals"] &&
            !node["space_diagonals"] && !node["youngs_modulus"]) {
          fail(path + ".stiffness", node, "missing (N/m, for every spring family)");
        }
        break;
      }
      case BodyType::kRope: {
        if (!node["nodes"]) fail(path + ".nodes", node, "missing (number of nodes)");
        spec.rope_nodes = integer(node["nodes"], path + ".nodes");
        if (node["start"]) spec.start_m = vec3(node["start"], path + ".start");
        if (node["end"]) spec.end_m = vec3(node["end"], path + ".end");
        spec.edges = base;
        if (node["bend"]) spec.bend = family(node["bend"], path + ".bend", SpringParams{});
        break;
      }
      case BodyType::kMesh: {
        if (!node["file"]) fail(path + ".file", node, "missing (a .obj, .node or .ele file)");
        spec.mesh_file = string(node["file"], path + ".file");
        if (node["scale"]) spec.mesh_scale = number(node["scale"], path + ".scale");
        if (!base.enabled && !node["youngs_modulus"]) {
          fail(path + ".stiffness", node, "missing (N/m, or a material: youngs_modulus)");
        }
        spec.edges = base;
        if (node["bend"]) spec.bend = family(node["bend"], path + ".bend", SpringParams{});
        break;
      }
      case BodyType::kCustom: {
        if (!node["nodes"]) fail(path + ".nodes", node, "missing (list of [x, y, z, mass])");
        const YAML::Node& nodes = node["nodes"];
        mark(path + ".nodes", nodes);
        if (!nodes.IsSequence()) fail(path + ".nodes", nodes, "expected a list of [x, y, z, mass]");
        for (std::size_t k = 0; k < nodes.size(); ++k) {
          const auto v = numbers(nodes[k], path + ".nodes[" + std::to_string(k) + "]", 4);
          spec.custom_nodes.emplace_back(v[0], v[1], v[2], v[3]);
        }
        if (node["springs"]) {
          const YAML::Node& springs = node["springs"];
          mark(path + ".springs", springs);
          if (!springs.IsSequence()) fail(path + ".springs", springs, "expected a list");
          for (std::size_t k = 0; k < springs.size(); ++k) {
            const std::string sp = path + ".springs[" + std::to_string(k) + "]";
            const YAML::Node& row = springs[k];
            mark(sp, row);
            if (!row.IsSequence() || (row.size() != 4 && row.size() != 5)) {
              fail(sp, row,
                   "expected [i, j, stiffness, damping] or [i, j, stiffness, damping, "
                   "rest_length], got " +
                       text(row));
            }
            CustomSpring cs;
            cs.i = integer(row[0], sp + "[0]");
            cs.j = integer(row[1], sp + "[1]");
            cs.stiffness_n_per_m = number(row[2], sp + "[2]");
            cs.damping_n_s_per_m = number(row[3], sp + "[3]");
            if (row.size() == 5) cs.rest_length_m = number(row[4], sp + "[4]");
            spec.custom_springs.push_back(cs);
          }
        }
        if (node["triangles"]) {
          const YAML::Node& tris = node["triangles"];
          if (!tris.IsSequence()) fail(path + ".triangles", tris, "expected a list of [a, b, c]");
          for (std::size_t k = 0; k < tris.size(); ++k) {
            const std::string tp = path + ".triangles[" + std::to_string(k) + "]";
            const auto t = integers(tris[k], tp);
            if (t.size() != 3) fail(tp, tris[k], "expected [a, b, c]");
            for (int c = 0; c < 3; ++c) mark(tp + "[" + std::to_string(c) + "]", tris[k]);
            spec.custom_triangles.push_back({{t[0], t[1], t[2]}});
          }
        }
        if (node["velocities"]) {
          const YAML::Node& vel = node["velocities"];
          mark(path + ".velocities", vel);
          if (!vel.IsSequence()) fail(path + ".velocities", vel, "expected a list of [vx, vy, vz]");
          for (std::size_t k = 0; k < vel.size(); ++k) {
            spec.custom_velocities.push_back(
                vec3(vel[k], path + ".velocities[" + std::to_string(k) + "]"));
          }
        }
        break;
      }
    }
    return spec;
  }

  Obstacle obstacle(const YAML::Node& node, const std::string& path) {
    mark(path, node);
    if (!node.IsMap()) fail(path, node, "expected a map describing an obstacle");
    Obstacle o;
    if (!node["type"]) fail(path + ".type", node, "missing (plane, sphere or capsule)");
    const std::string type = string(node["type"], path + ".type");
    if (type == "plane") {
      o.type = ObstacleType::kPlane;
      only_keys(node, path,
                {"name", "type", "point", "normal", "frame_id", "friction", "surface"});
      if (node["point"]) o.point = vec3(node["point"], path + ".point");
      if (node["normal"]) o.normal = vec3(node["normal"], path + ".normal");
      mark(path + ".normal", node["normal"] ? node["normal"] : node);
    } else if (type == "sphere" || type == "capsule") {
      o.type = type == "sphere" ? ObstacleType::kSphere : ObstacleType::kCapsule;
      if (o.type == ObstacleType::kSphere) {
        only_keys(node, path,
                  {"name", "type", "center", "radius", "frame_id", "friction", "surface"});
        if (!node["center"]) fail(path + ".center", node, "missing ([x, y, z] m)");
        o.point = vec3(node["center"], path + ".center");
      } else {
        only_keys(node, path,
                  {"name", "type", "a", "b", "radius", "frame_id", "friction", "surface"});
        if (!node["a"] || !node["b"])
          fail(path + ".a", node, "missing: a capsule needs ends a and b");
        o.point = vec3(node["a"], path + ".a");
        o.end = vec3(node["b"], path + ".b");
      }
      if (!node["radius"]) fail(path + ".radius", node, "missing (m)");
      o.radius_m = number(node["radius"], path + ".radius");
    } else {
      fail(path + ".type", node["type"],
           "unknown obstacle type '" + type + "' (expected plane, sphere or capsule)");
    }
    if (node["name"]) o.name = string(node["name"], path + ".name");
    mark(path + ".name", node);
    if (node["frame_id"]) o.frame_id = string(node["frame_id"], path + ".frame_id");
    if (node["friction"])
      friction(node["friction"], path + ".friction", &o.friction_static, &o.friction_kinetic);
    if (node["surface"]) o.surface = boolean(node["surface"], path + ".surface");
    return o;
  }

  // contact: {self: bool, bodies: bool, thickness: m, friction: mu | {static, kinetic}}.
  BodyContact contact(const YAML::Node& node) {
    mark("contact", node);
    if (!node.IsMap()) fail("contact", node, "expected {self, bodies, thickness, friction}");
    only_keys(node, "contact", {"self", "bodies", "thickness", "friction"});
    BodyContact c;
    if (node["self"]) c.self = boolean(node["self"], "contact.self");
    if (node["bodies"]) c.bodies = boolean(node["bodies"], "contact.bodies");
    if (!node["thickness"]) fail("contact.thickness", node, "missing (m)");
    c.thickness_m = number(node["thickness"], "contact.thickness");
    if (node["friction"])
      friction(node["friction"], "contact.friction", &c.friction_static, &c.friction_kinetic);
    return c;
  }

  // friction: mu (static = kinetic), or {static: mu_s, kinetic: mu_k} (kinetic defaults to
  // static). The ranges are checked with the obstacle (check_friction).
  void friction(const YAML::Node& node, const std::string& path, double* mu_static,
                double* mu_kinetic) {
    mark(path, node);
    if (node.IsScalar()) {
      *mu_static = *mu_kinetic = number(node, path);
      return;
    }
    if (!node.IsMap()) fail(path, node, "expected mu, or {static: mu_s, kinetic: mu_k}");
    only_keys(node, path, {"static", "kinetic"});
    if (!node["static"]) fail(path + ".static", node, "missing (the static coefficient)");
    *mu_static = number(node["static"], path + ".static");
    *mu_kinetic = node["kinetic"] ? number(node["kinetic"], path + ".kinetic") : *mu_static;
  }

  void top(const YAML::Node& root) {
    if (!root.IsMap()) fail("scene", root, "expected a map with 'bodies', got " + text(root));
    only_keys(
        root, "",
        {"frame_id", "gravity", "environment_damping", "integrator", "time_step", "safety_factor",
         "time_step_bound", "max_time_step", "projective_iterations", "vbd_iterations",
         "vbd_multigrid", "threads", "contact", "fast_path", "obstacles", "bodies"});
    Settings& s = scene_.settings;
    if (root["frame_id"]) s.frame_id = string(root["frame_id"], "frame_id");
    if (root["gravity"]) s.gravity_m_per_s2 = vec3(root["gravity"], "gravity");
    if (root["environment_damping"]) {
      s.environment_damping_per_s = number(root["environment_damping"], "environment_damping");
    }
    if (root["integrator"]) {
      const std::string name = string(root["integrator"], "integrator");
      if (!parse_integrator(name, &s.integrator)) {
        fail("integrator", root["integrator"],
             "unknown integrator '" + name + "' (expected one of: " + integrator_names() + ")");
      }
    }
    if (root["time_step"]) {
      const YAML::Node& ts = root["time_step"];
      if (ts.IsScalar() && ts.Scalar() == "auto") {
        s.time_step_auto = true;
        mark("time_step", ts);
      } else {
        s.time_step_auto = false;
        s.time_step_s = number(ts, "time_step");
      }
    }
    if (root["safety_factor"]) s.safety_factor = number(root["safety_factor"], "safety_factor");
    if (root["time_step_bound"]) {
      const std::string name = string(root["time_step_bound"], "time_step_bound");
      if (!parse_time_step_bound(name, &s.time_step_bound)) {
        fail("time_step_bound", root["time_step_bound"],
             "unknown bound '" + name +
                 "' (expected one of: current_configuration, any_configuration)");
      }
    }
    if (root["max_time_step"]) s.max_time_step_s = number(root["max_time_step"], "max_time_step");
    if (root["threads"]) s.threads = integer(root["threads"], "threads");
    if (root["fast_path"]) s.fast_path = boolean(root["fast_path"], "fast_path");
    if (root["contact"]) s.contact = contact(root["contact"]);
    if (root["projective_iterations"]) {
      s.projective_iterations = integer(root["projective_iterations"], "projective_iterations");
    }
    if (root["vbd_iterations"]) {
      s.vbd_iterations = integer(root["vbd_iterations"], "vbd_iterations");
    }
    if (root["vbd_multigrid"]) s.vbd_multigrid = boolean(root["vbd_multigrid"], "vbd_multigrid");
    if (root["obstacles"]) {
      const YAML::Node& obs = root["obstacles"];
      if (!obs.IsSequence()) fail("obstacles", obs, "expected a list of obstacles");
      for (std::size_t k = 0; k < obs.size(); ++k) {
        scene_.obstacles.push_back(obstacle(obs[k], "obstacles[" + std::to_string(k) + "]"));
      }
    }
    if (!root["bodies"]) fail("bodies", root, "missing (a list of bodies)");
    const YAML::Node& bodies = root["bodies"];
    mark("bodies", bodies);
    if (!bodies.IsSequence())
      fail("bodies", bodies, "expected a list of bodies, got " + text(bodies));
    for (std::size_t b = 0; b < bodies.size(); ++b) {
      scene_.bodies.push_back(body(bodies[b], "bodies[" + std::to_string(b) + "]"));
    }
  }

 private:
  Scene& scene_;
};

}  // namespace

Scene parse_scene(const std::string& yaml_text, const std::string& source_name) {
  Scene scene;
  scene.source = source_name;
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    std::ostringstream m;
    m << source_name << ":" << e.mark.line + 1 << ": YAML syntax error: " << e.msg;
    throw SceneError(m.str());
  }
  try {
    Reader(scene).top(root);
  } catch (const YAML::Exception& e) {  // anything yaml-cpp rejects that the reader did not
    std::ostringstream m;
    m << source_name << ":" << e.mark.line + 1 << ": " << e.msg;
    throw SceneError(m.str());
  }
  return scene;
}

Scene load_scene_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw SceneError(path + ": cannot open scene file");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw SceneError(path + ": cannot read scene file");
  std::string name = path;
  std::string directory;
  const auto slash = name.find_last_of('/');
  if (slash != std::string::npos) {
    directory = name.substr(0, slash);
    if (directory.empty()) directory = "/";
    name = name.substr(slash + 1);
  }
  Scene scene = parse_scene(text.str(), name);
  scene.directory = directory;
  return scene;
}

}  // namespace mass_spring_sim
