// libFuzzer target for the scene loader: any byte string goes through parse_scene() and
// build_model(); a scene that builds becomes a World that is stepped a few steps.
//
// What counts as a finding (libFuzzer stops and writes the input):
//  - a sanitizer report (ASan: out-of-bounds, use-after-free, leak; UBSan: overflow, bad cast,
//    float-to-int overflow, ...), a crash, a hang (-timeout) or a huge allocation
//    (-malloc_limit_mb / -rss_limit_mb);
//  - any exception other than SceneError: bad input must be rejected with a SceneError;
//  - a model that build_model() accepted with a non-finite or non-positive value in it, or a
//    state with a non-finite position after step() (step() promises never to keep NaN).
//
//   scripts/fuzz.sh MINUTES
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "mass_spring_sim/core/scene.h"
#include "mass_spring_sim/core/world.h"

namespace mss = mass_spring_sim;

namespace {

[[noreturn]] void fail(const char* what) {
  std::fprintf(stderr, "fuzz_scene: invariant broken: %s\n", what);
  std::abort();
}

// What build_model() guarantees to the World (model.h shape comments).
void check_model(const mss::Model& m) {
  const int n = m.node_count();
  if (static_cast<int>(m.inv_mass.size()) != n || m.initial_positions.cols() != n ||
      m.initial_velocities.cols() != n || static_cast<int>(m.initially_pinned.size()) != n) {
    fail("array shapes disagree with the node count");
  }
  for (int k = 0; k < n; ++k) {
    if (!(std::isfinite(m.mass[k]) && m.mass[k] > 0.0)) fail("mass not finite and > 0");
    if (!std::isfinite(m.inv_mass[k])) fail("inverse mass not finite");
  }
  if (!m.initial_positions.allFinite()) fail("initial position not finite");
  if (!m.initial_velocities.allFinite()) fail("initial velocity not finite");
  const mss::Springs& s = m.springs;
  for (int k = 0; k < s.size(); ++k) {
    if (s.i[k] < 0 || s.i[k] >= n || s.j[k] < 0 || s.j[k] >= n) fail("spring index out of range");
    if (!(std::isfinite(s.stiffness[k]) && s.stiffness[k] >= 0.0)) fail("stiffness");
    if (!(std::isfinite(s.damping[k]) && s.damping[k] >= 0.0)) fail("damping");
    if (!(std::isfinite(s.rest_length[k]) && s.rest_length[k] >= 0.0)) fail("rest length");
  }
  for (const auto& t : m.triangles) {
    for (int v : t) {
      if (v < 0 || v >= n) fail("triangle index out of range");
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  mss::Model model;
  try {
    // Limits far below the defaults keep every execution fast (milliseconds); the defaults
    // themselves are checked by test_fuzz_regressions.cpp.
    mss::SceneLimits limits;
    limits.max_nodes = 4000;
    limits.max_springs = 40000;
    limits.max_modal_nodes = 300;  // damping_ratio's mode solve stays in milliseconds
    model = mss::build_model(mss::parse_scene(text, "fuzz.yaml"), limits);
  } catch (const mss::SceneError&) {
    return 0;  // rejected with a message: the expected answer to bad input
  }
  check_model(model);
  // More threads only repeat the same work (the step is identical on any count, test_world.cpp
  // checks that); two keep the OpenMP path covered and the executions fast.
  if (model.settings.threads > 2) model.settings.threads = 2;
  mss::World world(std::move(model));
  for (int k = 0; k < 4; ++k) {
    if (!world.step()) world.recover();
  }
  world.check_stability();
  if (!world.state().x.allFinite() || !world.state().v.allFinite()) {
    fail("non-finite state after step()");
  }
  return 0;
}
