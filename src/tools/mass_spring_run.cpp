// mass_spring_run: runs a scene without ROS and prints one JSON object on stdout.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include "mass_spring_sim/core/isa.h"
#include "mass_spring_sim/core/scene.h"
#include "mass_spring_sim/core/world.h"
#include "run_options.h"

namespace mss = mass_spring_sim;

namespace {

void write_rows(std::ostream& out, const mss::World& world) {
  const mss::Model& m = world.model();
  const mss::State& s = world.state();
  char line[512];
  for (const mss::Body& b : m.bodies) {
    for (int k = 0; k < b.node_count; ++k) {
      const int g = b.first_node + k;
      std::snprintf(line, sizeof line, "%.9g,%s,%d,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n",
                    s.time_s, b.name.c_str(), k, s.x(0, g), s.x(1, g), s.x(2, g), s.v(0, g),
                    s.v(1, g), s.v(2, g));
      out << line;
    }
  }
}

const char* kCsvHeader = "time,body,node,x,y,z,vx,vy,vz\n";

std::string json_number(double v) {
  if (!std::isfinite(v)) return "null";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

// The scene of `opt` (with --integrator) built into `model`; false after printing the error.
bool load_model(const mss::RunOptions& opt, mss::Model* model) {
  mss::Scene scene;
  try {
    scene = mss::load_scene_file(opt.scene_path);
    if (!opt.scene_dir.empty()) scene.directory = opt.scene_dir;
    if (!opt.integrator.empty() &&
        !mss::parse_integrator(opt.integrator, &scene.settings.integrator)) {
      throw mss::SceneError("--integrator: unknown integrator '" + opt.integrator +
                            "' (expected one of: " + mss::integrator_names() + ")");
    }
  } catch (const mss::SceneError& e) {
    std::cerr << "mass_spring_run: " << e.what() << "\n";
    return false;
  }
  try {
    *model = mss::build_model(scene);
  } catch (const mss::SceneError& e) {
    std::cerr << "mass_spring_run: " << e.what() << "\n";
    return false;
  }
  return true;
}

// The steps of --duration, in pieces up to the next blow-up check (World::step_n runs each as
// one batch) or the next trajectory row, with progress on stderr every 2 s unless --quiet.
// Returns false when a step blew up.
bool run_steps(const mss::RunOptions& opt, mss::World& world, std::ofstream& trajectory) {
  const double dt = world.time_step_s();
  const long long steps = static_cast<long long>(std::ceil(opt.duration_s / dt - 1e-9));
  auto last_report = std::chrono::steady_clock::now();
  long long done = 0;
  while (done < steps) {
    long long piece = std::min<long long>(steps - done, world.steps_to_check());
    if (trajectory.is_open()) piece = std::min<long long>(piece, opt.every - done % opt.every);
    const int good = world.step_n(static_cast<int>(piece));
    done += good;
    if (good < piece) return false;
    if (trajectory.is_open() && done % opt.every == 0) write_rows(trajectory, world);
    if (!opt.quiet) {
      const auto now = std::chrono::steady_clock::now();
      if (now - last_report > std::chrono::seconds(2)) {
        last_report = now;
        std::fprintf(stderr, "mass_spring_run: %5.1f %%  t = %.4g s of %.4g s\n",
                     100.0 * done / steps, world.state().time_s, opt.duration_s);
      }
    }
  }
  return true;
}

// [x, y, z]
std::string json_vector(const Eigen::Vector3d& v) {
  return "[" + json_number(v.x()) + ", " + json_number(v.y()) + ", " + json_number(v.z()) + "]";
}

// With body contact between bodies: what each body put on each other in the last step
// (World::body_load: force [N] on the other body, moment [N m] about the world's origin).
std::string json_body_contact(const mss::World& world) {
  const mss::Model& model = world.model();
  if (!model.settings.contact.bodies || model.bodies.size() < 2) return "";
  std::string out;
  for (std::size_t from = 0; from < model.bodies.size(); ++from) {
    for (std::size_t to = 0; to < model.bodies.size(); ++to) {
      if (from == to) continue;
      const mss::ContactLoad load = world.body_load(static_cast<int>(from), static_cast<int>(to));
      out += std::string(out.empty() ? "" : ", ") + "{\"body\": \"" + model.bodies[from].name +
             "\", \"on_body\": \"" + model.bodies[to].name +
             "\", \"pairs\": " + std::to_string(load.nodes) +
             ", \"force\": " + json_vector(load.force) +
             ", \"moment\": " + json_vector(load.moment) + "}";
    }
  }
  return ", \"body_contact\": [" + out + "]";
}

// With obstacles: the contact load of each body on each obstacle in the last step
// (World::contact_load: force [N] on the obstacle, moment [N m] about its pose's origin).
std::string json_contact(const mss::World& world) {
  const mss::Model& model = world.model();
  if (model.obstacles.empty()) return "";
  std::string out = ", \"contact\": [";
  for (std::size_t k = 0; k < model.obstacles.size(); ++k) {
    for (std::size_t b = 0; b < model.bodies.size(); ++b) {
      const mss::ContactLoad load =
          world.contact_load(static_cast<int>(b), static_cast<int>(k));
      out += (k + b > 0 ? ", " : "") + std::string("{\"obstacle\": \"") +
             model.obstacles[k].name + "\", \"body\": \"" + model.bodies[b].name +
             "\", \"nodes\": " + std::to_string(load.nodes) +
             (model.obstacles[k].surface ? ", \"triangles\": " + std::to_string(load.triangles)
                                         : std::string()) +
             ", \"force\": " + json_vector(load.force) +
             ", \"moment\": " + json_vector(load.moment) + "}";
    }
  }
  return out + "]";
}

// A 64-bit hash as 16 hexadecimal digits (a JSON number would lose bits).
std::string hex_hash(std::uint64_t h) {
  char buf[24];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

// The run's figures as one JSON object on stdout: "state_hash" the World's (World::state_hash,
// the same on every thread count and every instruction-set level), "isa" the kernels' level.
void print_result(const mss::World& world, double wall) {
  const mss::Diagnostics d = world.diagnostics();
  std::cout << "{\"nodes\": " << world.model().node_count()
            << ", \"springs\": " << world.model().spring_count() << ", \"steps\": " << d.steps
            << ", \"time_step\": " << json_number(d.time_step_s)
            << ", \"critical_time_step\": " << json_number(d.critical_time_step_s)
            << ", \"simulated_seconds\": " << json_number(d.time_s)
            << ", \"wall_seconds\": " << json_number(wall)
            << ", \"kinetic_energy\": " << json_number(d.kinetic_energy_j)
            << ", \"potential_energy\": " << json_number(d.potential_energy_j())
            << ", \"max_strain\": " << json_number(d.max_strain)
            << ", \"instability_events\": " << d.instability_events
            << ", \"state_hash\": \"" << hex_hash(world.state_hash()) << "\""
            << ", \"isa\": \"" << mss::isa_level_name() << "\"" << json_contact(world)
            << json_body_contact(world) << "}"
            << std::endl;
}

}  // namespace

int main(int argc, char** argv) {
  mss::RunOptions opt;
  std::string error;
  bool help = false;
  if (!mss::parse_run_options(std::vector<std::string>(argv + 1, argv + argc), &opt, &error,
                              &help)) {
    std::cerr << "mass_spring_run: " << error << "\n" << mss::run_usage();
    return 2;
  }
  if (help) {
    std::cout << mss::run_usage();
    return 0;
  }

  // The kernels' level (isa.h), refused before anything runs if MASS_SPRING_SIM_ISA asks for
  // one that cannot be had.
  try {
    mss::isa_level();
  } catch (const mss::IsaError& e) {
    std::cerr << "mass_spring_run: " << e.what() << "\n";
    return 2;
  }
  mss::Model model;
  if (!load_model(opt, &model)) return 2;
  mss::World world(std::move(model));
  if (opt.time_step_given) {
    if (opt.time_step_auto) {
      world.set_time_step_auto();
    } else {
      std::string warning;
      world.set_time_step(opt.time_step_s, &warning);
      if (!warning.empty()) std::cerr << "mass_spring_run: warning: " << warning << "\n";
    }
  }

  std::ofstream trajectory;
  if (!opt.trajectory_path.empty()) {
    trajectory.open(opt.trajectory_path);
    if (!trajectory) {
      std::cerr << "mass_spring_run: --trajectory: cannot write '" << opt.trajectory_path << "'\n";
      return 2;
    }
    trajectory << kCsvHeader;
    write_rows(trajectory, world);
  }

  const auto t0 = std::chrono::steady_clock::now();
  bool blew_up = !run_steps(opt, world, trajectory);
  if (!blew_up && !world.check_stability()) blew_up = true;
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  if (!opt.final_path.empty()) {
    std::ofstream final_out(opt.final_path);
    if (!final_out) {
      std::cerr << "mass_spring_run: --final: cannot write '" << opt.final_path << "'\n";
      return 2;
    }
    final_out << kCsvHeader;
    write_rows(final_out, world);
  }

  print_result(world, wall);
  if (blew_up) {
    std::cerr << "mass_spring_run: numerical blow-up: " << world.instability().reason << "\n";
    return 3;
  }
  return 0;
}
