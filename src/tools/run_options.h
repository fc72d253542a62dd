// Command line of mass_spring_run (parsed apart from main so that tests can check it).
#pragma once

#include <string>
#include <vector>

namespace mass_spring_sim {

struct RunOptions {
  std::string scene_path;
  std::string scene_dir;        // empty: the scene file's; mesh files are relative to it
  double duration_s = 1.0;
  bool time_step_given = false;
  bool time_step_auto = false;
  double time_step_s = 0.0;
  std::string integrator;       // empty: the scene's
  std::string trajectory_path;  // empty: none
  int every = 1;                // trajectory: every N-th step
  std::string final_path;       // empty: none
  bool quiet = false;           // no progress on stderr
};

// Returns false and sets `error` on a bad argument; `help` is set for -h/--help.
bool parse_run_options(const std::vector<std::string>& args, RunOptions* out, std::string* error,
                       bool* help);
const char* run_usage();

}  // namespace mass_spring_sim
