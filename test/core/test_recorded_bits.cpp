// The bits of every scripted run, recorded (issue 23's invariant): a change that only moves code
// keeps every hash below. The bits depend on the compiler, its optimisation and the flags the
// core was built with (with vector units wider than SSE, Eigen sums in another order), so the
// table is compared only in a build with the signature it was recorded in, and skipped (saying
// so) in any other. They do not depend on the level the kernels run at (isa.h): every level
// gives the same bits, which EveryLevelGivesTheSameBits checks on each level this CPU has.
// MSS_RECORD_BITS=1 prints the table of this build.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <map>
#include <string>

#include "hash.h"
#include "mass_spring_sim/core/isa.h"
#include "mass_spring_sim/core/scene.h"
#include "mass_spring_sim/core/session.h"
#include "mass_spring_sim/core/world_state.h"
#include "test_util.h"

namespace mass_spring_sim {
namespace {

using test::model_from_yaml;

// What decides the bits besides the source: the compiler, optimisation, the flags of the code
// compiled once (this test's are the core's: CMakeLists.txt gives the package's targets the same
// options). Not the kernels' level, chosen at run time.
std::string build_signature() {
  std::string s = "gcc " __VERSION__;
#ifdef __OPTIMIZE__
  s += " optimised";
#endif
#ifdef __FMA__
  s += " fma";
#endif
#ifdef __AVX__
  s += " avx";
#endif
#ifdef __AVX2__
  s += " avx2";
#endif
#ifdef __AVX512F__
  s += " avx512f";
#endif
#ifdef __SANITIZE_ADDRESS__
  s += " asan";
#endif
#ifdef __SANITIZE_THREAD__
  s += " tsan";
#endif
  return s;
}

// A cloth and a rope over a sphere, with tearing: every kind of command (test_replay.cpp's scene).
const char* kSession = R"(
environment_damping: 0.4
obstacles:
  - {name: tool, type: sphere, center: [0.3, 0.3, 0.6], radius: 0.12}
bodies:
  - {name: c, type: cloth, rows: 10, cols: 10, size: [0.6, 0.6], origin: [0, 0, 1], mass: 0.1,
     stiffness: 200, damping: 0.01, shear: {stiffness: 80}, tear_strain: 0.6, pinned: [0, 9]}
  - {name: r, type: rope, nodes: 6, start: [1, 0, 1], end: [1, 0, 0.5], mass: 0.03,
     stiffness: 80, pinned: [0]})";

Command make(Command::Type t, std::string body, std::vector<int> nodes,
             std::vector<Eigen::Vector3d> positions = {}) {
  return Command(t, std::move(body), std::move(nodes), std::move(positions));
}

// Every command once, a drag, tuning, a moved tool; the hash of the state after each command and
// at the end, chained.
std::uint64_t session(IntegratorType integrator, int threads) {
  World w(model_from_yaml(kSession));
  EXPECT_TRUE(w.set_threads(threads));
  WordHash chain;
  auto run = [&](int steps, Command c) {
    w.step_n(steps);
    EXPECT_TRUE(apply(w, c).status) << command_name(c.type);
    chain.value(w.state_hash());
  };
  Command integ = make(Command::Type::kSetIntegrator, {}, {});
  integ.name = integrator_name(integrator);
  run(0, integ);
  for (int k = 0; k <= 5; ++k) {
    run(k == 0 ? 40 : 7, make(Command::Type::kGrab, "c", {95},
                              {Eigen::Vector3d(0.3, 0.6 + 0.02 * k, 1.0 - 0.03 * k)}));
  }
  run(20, make(Command::Type::kRelease, "c", {95}));
  run(10, make(Command::Type::kPin, "c", {99}, {Eigen::Vector3d(0.62, 0.62, 0.95)}));
  Command tool = make(Command::Type::kObstaclePose, {}, {});
  tool.name = "tool";
  tool.pose =
      Eigen::Translation3d(0.0, 0.0, 0.25) * Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitX());
  run(15, tool);
  run(15, make(Command::Type::kCut, "c", {44, 45}));
  run(10, make(Command::Type::kGrab, "r", {4, 5},
               {Eigen::Vector3d(1.1, 0.0, 0.6), Eigen::Vector3d(1.2, 0.0, 0.5)}));
  Command scale = make(Command::Type::kSpringScale, "c", {});
  scale.values = {1.5, 0.5};
  run(10, scale);
  Command damping = make(Command::Type::kEnvironmentDamping, {}, {});
  damping.values = {0.2};
  run(10, damping);
  Command safety = make(Command::Type::kSafetyFactor, {}, {});
  safety.values = {0.7};
  run(10, safety);
  run(10, make(Command::Type::kRelease, "r", {4, 5}));
  run(10, make(Command::Type::kUnpin, "c", {0}));
  w.step_n(60);
  // Saved, loaded into a fresh world, stepped on.
  World loaded(model_from_yaml(kSession));
  WorldState saved;
  EXPECT_TRUE(decode_state(loaded.model(), encode_state(w), &saved));
  EXPECT_TRUE(loaded.set_state(saved));
  loaded.step_n(40);
  chain.value(w.state_hash());
  chain.value(loaded.state_hash());
  return chain.get();
}

// The fast paths' scripted run (test_util.h) on a cloth and a cube.
std::uint64_t grid_run(int threads) {
  const char* scene = R"(
bodies:
  - {name: c, type: cloth, rows: 24, cols: 24, size: [1, 1], origin: [0, 0, 1], mass: 0.2,
     stiffness: 500, damping: 0.05, shear: {stiffness: 500, damping: 0.05}, pinned: [0, 23]})";
  const test::Script script{"c", {300, 301}, 575, 23, Eigen::Vector3d(0.1, 0.0, -0.05),
                            Eigen::Vector3d(0.0, 0.05, 0.0), Eigen::Vector3d(-0.05, 0.1, 0.0)};
  return test::scripted_run(scene, script, threads, true).state_hash();
}

std::uint64_t lattice_run(int threads) {
  const char* scene = R"(
environment_damping: 0.5
bodies:
  - {name: b, type: cube, cells: [4, 3, 5], size: [0.4, 0.3, 0.5], origin: [0, 0, 1], mass: 1.0,
     stiffness: 2000, damping: 0.1, edges: true, face_diagonals: true,
     space_diagonals: {stiffness: 1000}, pinned: [100, 104]})";
  const test::Script script{"b", {57, 58}, 12, 100, Eigen::Vector3d(0.0, 0.05, -0.02),
                            Eigen::Vector3d(-0.02, 0.0, 0.01), Eigen::Vector3d(0.03, 0.0, 0.0)};
  return test::scripted_run(scene, script, threads, true).state_hash();
}

// The tissue block of config/ (a tetrahedral mesh on a table, damping_ratio), a node dragged.
std::uint64_t mesh_run(int threads) {
  World w(build_model(load_scene_file(test::source_path("config/tissue_block.yaml"))));
  EXPECT_TRUE(w.set_threads(threads));
  w.step_n(150);
  const int top = w.model().node_count() - 1;
  EXPECT_TRUE(w.grab("tissue", top, w.state().x.col(top) + Eigen::Vector3d(0.01, 0.0, 0.01)));
  w.step_n(150);
  return w.state_hash();
}

// vbd and bdf2 at 30x the critical step with the multigrid, and projective dynamics there too.
std::uint64_t large_step_run(IntegratorType integrator) {
  World w(model_from_yaml(R"(
environment_damping: 0.2
bodies:
  - {name: c, type: cloth, rows: 16, cols: 16, size: [0.5, 0.5], origin: [0, 0, 1], mass: 0.1,
     stiffness: 300, damping: 0.02, shear: {stiffness: 100}, pinned: [0, 15]})"));
  const double dt = 30.0 * w.critical_time_step_s();  // central difference's, the scene's method
  w.set_integrator(integrator);
  EXPECT_TRUE(w.set_time_step(dt));
  w.step_n(60);
  return w.state_hash();
}

std::map<std::string, std::uint64_t> recorded_runs() {
  std::map<std::string, std::uint64_t> runs;
  for (IntegratorType t :
       {IntegratorType::kCentralDifference, IntegratorType::kSymplecticEuler,
        IntegratorType::kVelocityVerlet, IntegratorType::kRk4, IntegratorType::kImplicitEuler,
        IntegratorType::kProjectiveDynamics, IntegratorType::kVertexBlockDescent,
        IntegratorType::kBdf2}) {
    runs["session " + integrator_name(t)] = session(t, 1);
  }
  runs["session central_difference 2 threads"] = session(IntegratorType::kCentralDifference, 2);
  runs["grid 1 thread"] = grid_run(1);
  runs["grid 2 threads"] = grid_run(2);
  runs["lattice 1 thread"] = lattice_run(1);
  runs["lattice 2 threads"] = lattice_run(2);
  runs["mesh 1 thread"] = mesh_run(1);
  runs["mesh 2 threads"] = mesh_run(2);
  for (IntegratorType t : {IntegratorType::kProjectiveDynamics, IntegratorType::kVertexBlockDescent,
                           IntegratorType::kBdf2}) {
    runs["large step " + integrator_name(t)] = large_step_run(t);
  }
  return runs;
}

// Recorded in the build of scripts/setup.sh (Release) on the project's CI machine, with the
// kernels dispatched by level (isa.h), their fused multiply-adds written out (kernels.cpp) and
// no contraction elsewhere (CMakeLists.txt).
const char* kRecordedSignature = "gcc 12.2.0 optimised";
const std::map<std::string, std::uint64_t> kRecorded = {
    {"grid 1 thread", 0x252999fc238f56a6ull},
    {"grid 2 threads", 0x252999fc238f56a6ull},
    {"large step bdf2", 0x220b55c06a3077c2ull},
    {"large step projective_dynamics", 0xd08465be14d02da6ull},
    {"large step vbd", 0x5454df7636377cd9ull},
    {"lattice 1 thread", 0x6a788715fca2db74ull},
    {"lattice 2 threads", 0x6a788715fca2db74ull},
    {"mesh 1 thread", 0xd243221ded56fcb7ull},
    {"mesh 2 threads", 0xd243221ded56fcb7ull},
    {"session bdf2", 0xd9e33a47fd2e272bull},
    {"session central_difference", 0xb1591d8b9dbd12c6ull},
    {"session central_difference 2 threads", 0xb1591d8b9dbd12c6ull},
    {"session implicit_euler", 0x3ece00542a476c90ull},
    {"session projective_dynamics", 0x2d80fe8602229229ull},
    {"session rk4", 0x85f32fa97223e44bull},
    {"session symplectic_euler", 0x6bbf9c856be8ef7dull},
    {"session vbd", 0xa171d9a68834d713ull},
    {"session velocity_verlet", 0x6a80d0372b6fccedull},
};

TEST(RecordedBits, EveryScriptedRunKeepsItsHash) {
  const std::map<std::string, std::uint64_t> runs = recorded_runs();
  if (std::getenv("MSS_RECORD_BITS")) {
    std::printf("const char* kRecordedSignature = \"%s\";\n", build_signature().c_str());
    for (const auto& [name, hash] : runs) {
      std::printf("    {\"%s\", 0x%016llxull},\n", name.c_str(),
                  static_cast<unsigned long long>(hash));
    }
  }
  if (build_signature() != kRecordedSignature) {
    GTEST_SKIP() << "the hashes were recorded by \"" << kRecordedSignature << "\", this build is \""
                 << build_signature() << "\"";
  }
  EXPECT_EQ(runs.size(), kRecorded.size());
  for (const auto& [name, hash] : kRecorded) {
    ASSERT_TRUE(runs.count(name)) << name;
    EXPECT_EQ(runs.at(name), hash) << name;
  }
}

}  // namespace
}  // namespace mass_spring_sim

namespace mass_spring_sim {
namespace {

// Every scripted run at every level this CPU has, each forced (set_isa_level): the same hashes
// as at the baseline level, run for run.
TEST(RecordedBits, EveryLevelGivesTheSameBits) {
  const IsaLevel chosen = isa_level();
  const IsaLevel levels[] = {IsaLevel::kBaseline, IsaLevel::kAvx2, IsaLevel::kAvx512};
  std::map<std::string, std::uint64_t> baseline;
  int compared = 0;
  for (IsaLevel level : levels) {
    if (static_cast<int>(level) > static_cast<int>(cpu_isa_level())) break;
    std::string error;
    ASSERT_TRUE(set_isa_level(level, &error)) << error;
    ASSERT_EQ(isa_level(), level);
    const std::map<std::string, std::uint64_t> runs = recorded_runs();
    if (level == IsaLevel::kBaseline) {
      baseline = runs;
      continue;
    }
    ++compared;
    ASSERT_EQ(runs.size(), baseline.size());
    for (const auto& [name, hash] : baseline) {
      EXPECT_EQ(runs.at(name), hash) << name << " at " << isa_name(level) << " and at baseline";
    }
  }
  std::string error;
  EXPECT_TRUE(set_isa_level(chosen, &error)) << error;
  if (compared == 0) GTEST_SKIP() << "this CPU has the baseline level only";
}

// A level the CPU lacks, or no level, is refused with the variable and the value named.
TEST(IsaLevel, BadRequestsAreRefusedByName) {
  IsaLevel level = IsaLevel::kAvx2;
  std::string error;
  EXPECT_FALSE(choose_isa_level("avx512", IsaLevel::kAvx2, &level, &error));
  EXPECT_EQ(error, "MASS_SPRING_SIM_ISA=avx512: this CPU lacks avx512 (its best level is avx2)");
  EXPECT_EQ(level, IsaLevel::kAvx2);
  EXPECT_FALSE(choose_isa_level("sse9", IsaLevel::kAvx512, &level, &error));
  EXPECT_EQ(error, "MASS_SPRING_SIM_ISA=sse9: no such level (expected baseline, avx2 or avx512)");
  EXPECT_TRUE(choose_isa_level("baseline", IsaLevel::kAvx2, &level, &error));
  EXPECT_EQ(level, IsaLevel::kBaseline);
  EXPECT_TRUE(choose_isa_level("", IsaLevel::kAvx2, &level, &error));
  EXPECT_EQ(level, IsaLevel::kAvx2);
  EXPECT_TRUE(choose_isa_level(nullptr, IsaLevel::kAvx512, &level, &error));
  EXPECT_EQ(level, IsaLevel::kAvx512);
}

}  // namespace
}  // namespace mass_spring_sim
