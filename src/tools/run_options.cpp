#include "run_options.h"

#include <cmath>
#include <cstdlib>

namespace mass_spring_sim {

namespace {

bool to_double(const std::string& s, double* out) {
  if (s.empty()) return false;
  char* end = nullptr;
  *out = std::strtod(s.c_str(), &end);
  return end && *end == '\0';
}

}  // namespace

const char* run_usage() {
  return "usage: mass_spring_run SCENE.yaml [--duration S] [--time-step S|auto]\n"
         "                       [--integrator NAME] [--trajectory FILE.csv] [--every N]\n"
         "                       [--final FILE.csv] [--scene-dir DIR] [--quiet]\n"
         "Runs a scene without ROS and prints one JSON object with the results.\n"
         "--scene-dir: mesh files are found in DIR instead of beside the scene file.\n"
         "Exit codes: 0 ok, 2 bad argument or scene, 3 numerical blow-up detected.\n";
}

bool parse_run_options(const std::vector<std::string>& args, RunOptions* out, std::string* error,
                       bool* help) {
  *help = false;
  RunOptions o;
  for (std::size_t k = 0; k < args.size(); ++k) {
    const std::string& a = args[k];
    auto value = [&](std::string* v) {
      if (k + 1 >= args.size()) {
        *error = a + ": missing value";
        return false;
      }
      *v = args[++k];
      return true;
    };
    std::string v;
    if (a == "-h" || a == "--help") {
      *help = true;
      return true;
    } else if (a == "--quiet") {
      o.quiet = true;
    } else if (a == "--duration") {
      if (!value(&v)) return false;
      if (!to_double(v, &o.duration_s) || !std::isfinite(o.duration_s) || o.duration_s < 0.0) {
        *error = "--duration: expected seconds >= 0, got '" + v + "'";
        return false;
      }
    } else if (a == "--time-step") {
      if (!value(&v)) return false;
      o.time_step_given = true;
      if (v == "auto") {
        o.time_step_auto = true;
      } else if (!to_double(v, &o.time_step_s) || !std::isfinite(o.time_step_s) ||
                 o.time_step_s <= 0.0) {
        *error = "--time-step: expected seconds > 0 or 'auto', got '" + v + "'";
        return false;
      }
    } else if (a == "--integrator") {
      if (!value(&o.integrator)) return false;
    } else if (a == "--trajectory") {
      if (!value(&o.trajectory_path)) return false;
    } else if (a == "--final") {
      if (!value(&o.final_path)) return false;
    } else if (a == "--scene-dir") {
      if (!value(&o.scene_dir)) return false;
      if (o.scene_dir.empty()) {
        *error = "--scene-dir: expected a directory, got ''";
        return false;
      }
    } else if (a == "--every") {
      if (!value(&v)) return false;
      double n = 0;
      if (!to_double(v, &n) || n < 1 || n != std::floor(n) || n > 1e9) {
        *error = "--every: expected an integer >= 1, got '" + v + "'";
        return false;
      }
      o.every = static_cast<int>(n);
    } else if (!a.empty() && a[0] == '-') {
      *error = "unknown option '" + a + "'";
      return false;
    } else if (o.scene_path.empty()) {
      o.scene_path = a;
    } else {
      *error = "more than one scene file given ('" + o.scene_path + "', '" + a + "')";
      return false;
    }
  }
  if (o.scene_path.empty()) {
    *error = "no scene file given";
    return false;
  }
  *out = o;
  return true;
}

}  // namespace mass_spring_sim
