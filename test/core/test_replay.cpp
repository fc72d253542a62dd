// Exact record and replay: a command log replayed on a fresh World gives the same state hash;
// three runs and two thread counts give the same bits under every integrator; a saved state
// loads bit-exact (and only into its own scene); set_state refuses bad input, naming the field.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "hash.h"
#include "mass_spring_sim/core/session.h"
#include "mass_spring_sim/core/world_state.h"
#include "test_util.h"

namespace mass_spring_sim {
namespace {

using test::model_from_yaml;

// A cloth over a spherical tool, with tearing: every kind of command and outcome has a part.
const char* kScene = R"(
environment_damping: 0.4
obstacles:
  - {name: tool, type: sphere, center: [0.3, 0.3, 0.6], radius: 0.12}
bodies:
  - {name: c, type: cloth, rows: 10, cols: 10, size: [0.6, 0.6], origin: [0, 0, 1], mass: 0.1,
     stiffness: 200, damping: 0.01, shear: {stiffness: 80}, tear_strain: 0.6, pinned: [0, 9]}
  - {name: r, type: rope, nodes: 6, start: [1, 0, 1], end: [1, 0, 0.5], mass: 0.03,
     stiffness: 80, pinned: [0]})";

struct Logged {
  std::int64_t step;
  Command command;
  std::uint64_t hash_after;
};

Command make(Command::Type t, std::string body = {}, std::vector<int> nodes = {},
             std::vector<Eigen::Vector3d> positions = {}) {
  return Command(t, std::move(body), std::move(nodes), std::move(positions));
}

// The scripted session: steps between commands, each command applied and logged with the step
// index it was applied at and the hash right after. `variant` moves one drag target by 1 ulp.
std::vector<Logged> session(World& w, IntegratorType integrator, bool variant = false) {
  std::vector<Logged> log;
  auto run = [&](int steps, Command c) {
    w.step_n(steps);
    const std::int64_t step = w.state().step;
    const CommandResult r = apply(w, c);
    EXPECT_TRUE(r.status) << command_name(c.type) << ": " << r.status.message;
    log.push_back({step, c, w.state_hash()});
  };
  Command integ = make(Command::Type::kSetIntegrator);
  integ.name = integrator_name(integrator);
  run(0, integ);
  run(40, make(Command::Type::kGrab, "c", {95}, {Eigen::Vector3d(0.3, 0.6, 1.0)}));
  for (int k = 1; k <= 5; ++k) {  // a drag: the target moves every few steps
    double y = 0.6 + 0.02 * k;
    if (variant && k == 3) y = std::nextafter(y, 1.0);
    run(7, make(Command::Type::kGrab, "c", {95}, {Eigen::Vector3d(0.3, y, 1.0 - 0.03 * k)}));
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
  Command scale = make(Command::Type::kSpringScale, "c");
  scale.values = {1.5, 0.5};
  run(10, scale);
  Command damping = make(Command::Type::kEnvironmentDamping);
  damping.values = {0.2};
  run(10, damping);
  Command safety = make(Command::Type::kSafetyFactor);
  safety.values = {0.7};
  run(10, safety);
  run(10, make(Command::Type::kRelease, "r", {4, 5}));
  run(10, make(Command::Type::kUnpin, "c", {0}));
  w.step_n(60);
  return log;
}

// Replays `log` on `w`: steps to each command's index, applies it, checks the hash after it.
void replay(World& w, const std::vector<Logged>& log, std::int64_t end_step) {
  for (std::size_t k = 0; k < log.size(); ++k) {
    ASSERT_LE(w.state().step, log[k].step) << "command " << k;
    w.step_n(static_cast<int>(log[k].step - w.state().step));
    ASSERT_TRUE(apply(w, log[k].command).status) << "command " << k;
    ASSERT_EQ(w.state_hash(), log[k].hash_after)
        << "diverged at command " << k << " (" << command_name(log[k].command.type) << ")";
  }
  w.step_n(static_cast<int>(end_step - w.state().step));
}

constexpr IntegratorType kAll[] = {
    IntegratorType::kCentralDifference, IntegratorType::kSymplecticEuler,
    IntegratorType::kVelocityVerlet,    IntegratorType::kRk4,
    IntegratorType::kImplicitEuler,     IntegratorType::kProjectiveDynamics,
    IntegratorType::kVertexBlockDescent, IntegratorType::kBdf2};

TEST(Replay, CommandLogOnAFreshWorldGivesTheSameHash) {
  World live(model_from_yaml(kScene));
  const std::vector<Logged> log = session(live, IntegratorType::kCentralDifference);
  ASSERT_EQ(log.size(), 17u);
  World again(model_from_yaml(kScene));
  replay(again, log, live.state().step);
  EXPECT_EQ(again.state().step, live.state().step);
  EXPECT_EQ(again.state_hash(), live.state_hash());
  EXPECT_EQ(again.state().x, live.state().x);
  EXPECT_EQ(again.state().v, live.state().v);
  // The hash sees a one-ulp change of one drag target.
  World other(model_from_yaml(kScene));
  session(other, IntegratorType::kCentralDifference, true);
  EXPECT_NE(other.state_hash(), live.state_hash());
}

TEST(StateHash, EveryBitOfTheStateCounts) {
  // WordHash, which state_hash uses: each step is a bijection of the running hash, so flipping
  // any one bit of the input changes the result; a shorter tail does not collide with its
  // zero-padded twin.
  double data[3] = {0.25, -1.5, 3.0};
  unsigned char flags[11] = {1, 0, 1, 1, 0, 0, 1, 0, 1, 1, 1};
  auto hash = [&](std::size_t flag_count) {
    WordHash h;
    h.bytes(data, sizeof data);
    h.bytes(flags, flag_count);
    return h.get();
  };
  const std::uint64_t base = hash(11);
  int unchanged = 0;
  auto* bytes = reinterpret_cast<unsigned char*>(data);
  for (std::size_t bit = 0; bit < 8 * sizeof data; ++bit) {
    bytes[bit / 8] ^= static_cast<unsigned char>(1u << (bit % 8));
    if (hash(11) == base) ++unchanged;
    bytes[bit / 8] ^= static_cast<unsigned char>(1u << (bit % 8));
  }
  for (std::size_t bit = 0; bit < 8 * sizeof flags; ++bit) {
    flags[bit / 8] ^= static_cast<unsigned char>(1u << (bit % 8));
    if (hash(11) == base) ++unchanged;
    flags[bit / 8] ^= static_cast<unsigned char>(1u << (bit % 8));
  }
  EXPECT_EQ(unchanged, 0);
  EXPECT_EQ(hash(11), base);
  flags[10] = 0;
  EXPECT_NE(hash(11), hash(10));  // trailing zero byte vs none
}

// Recorded hashes (bags of ~events, state files' fingerprints and checksums) stay valid only
// while both hashes give the same bits: one fixed input through every helper, with the values
// the hashes gave before WordHash and Fnv1a shared their helpers. The 3 flag bytes take
// WordHash's tail path.
template <typename Hash>
std::uint64_t pinned_input_hash() {
  Hash h;
  Matrix3Xd m(3, 2);
  m << 0.5, -1.25, 2.0, 0.0, 3.75, -0.0;
  h.matrix(m);
  h.array(std::vector<double>{1.0, 2.5, -3.0});
  h.array(std::vector<unsigned char>{1, 0, 1});
  h.value(std::int64_t{42});
  h.value(0.125);
  return h.get();
}

TEST(StateHash, KnownValuesOfAFixedInputDoNotChange) {
  EXPECT_EQ(pinned_input_hash<WordHash>(), 0xeda27c5c882307d4ull);
  EXPECT_EQ(pinned_input_hash<Fnv1a>(), 0xafd99a74e5b44d87ull);
  Fnv1a text;
  text.text("safety_factor");
  EXPECT_EQ(text.get(), 0x41bff752202e2232ull);
  EXPECT_EQ(WordHash().get(), 1469598103934665603ull);  // the start value, of no input
}

TEST(Determinism, ThreeRunsAndTwoThreadCountsGiveTheSameBitsUnderEveryIntegrator) {
  for (IntegratorType t : kAll) {
    std::vector<std::uint64_t> hashes;
    for (int threads : {1, 1, 1, 2}) {
      World w(model_from_yaml(kScene));
      ASSERT_TRUE(w.set_threads(threads));
      session(w, t);
      EXPECT_EQ(w.instability_events(), 0) << integrator_name(t);
      hashes.push_back(w.state_hash());
    }
    for (std::size_t k = 1; k < hashes.size(); ++k)
      EXPECT_EQ(hashes[k], hashes[0]) << integrator_name(t) << " run " << k;
  }
}

TEST(StateFile, SaveThenLoadStepsOnBitForBitUnderEveryIntegrator) {
  for (IntegratorType t : kAll) {
    World w(model_from_yaml(kScene));
    session(w, t);  // grabbed, pinned, cut, tool moved, scales changed
    ASSERT_TRUE(w.grab("c", 55, Eigen::Vector3d(0.2, 0.3, 0.7)));
    w.step_n(13);
    const std::string bytes = encode_state(w);
    const std::uint64_t at_save = w.state_hash();
    w.step_n(150);
    const std::uint64_t later = w.state_hash();
    // Into a fresh world of the same scene, and back into the one that went on.
    for (int target = 0; target < 2; ++target) {
      World fresh(model_from_yaml(kScene));
      World& into = target == 0 ? fresh : w;
      WorldState saved;
      ASSERT_TRUE(decode_state(into.model(), bytes, &saved)) << integrator_name(t);
      const Status st = into.set_state(saved);
      ASSERT_TRUE(st) << st.message;
      EXPECT_EQ(into.integrator(), t);
      EXPECT_EQ(into.state_hash(), at_save) << integrator_name(t);
      into.step_n(150);
      EXPECT_EQ(into.state_hash(), later) << integrator_name(t) << " into " << target;
    }
  }
}

class StateFileOnDisk : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("mss_state_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
            "_" + std::to_string(reinterpret_cast<std::uintptr_t>(this)));
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  std::filesystem::path dir_;
};

TEST_F(StateFileOnDisk, RoundTripAndRefusals) {
  World w(model_from_yaml(kScene));
  w.step_n(77);
  ASSERT_TRUE(w.cut("c", {33}, nullptr));
  const std::string file = path("s.state");
  const Status saved = save_state_file(w, file);
  ASSERT_TRUE(saved) << saved.message;
  EXPECT_FALSE(std::filesystem::exists(file + ".tmp"));
  const std::uint64_t hash = w.state_hash();
  w.step_n(40);
  const std::uint64_t later = w.state_hash();
  World fresh(model_from_yaml(kScene));
  const Status loaded = load_state_file(fresh, file);
  ASSERT_TRUE(loaded) << loaded.message;
  EXPECT_EQ(fresh.state_hash(), hash);
  fresh.step_n(40);
  EXPECT_EQ(fresh.state_hash(), later);

  // Each refusal names the file and the reason, and changes nothing.
  auto refused = [&](const std::string& p, const std::string& needle, const std::string& scene) {
    World into(model_from_yaml(scene));
    into.step_n(5);
    const std::uint64_t before = into.state_hash();
    const Status st = load_state_file(into, p);
    EXPECT_FALSE(st.ok) << needle;
    EXPECT_EQ(st.message.rfind("state file '" + p + "': ", 0), 0u) << st.message;
    EXPECT_NE(st.message.find(needle), std::string::npos) << st.message;
    EXPECT_EQ(into.state_hash(), before);
  };
  // Another scene: other sizes, or the same sizes with another stiffness.
  refused(file, "saved for another scene",
          "bodies: [{name: c, type: cloth, rows: 4, cols: 4, stiffness: 10, mass: 1}]");
  std::string stiffer = kScene;
  stiffer.replace(stiffer.find("stiffness: 200"), 14, "stiffness: 201");
  refused(file, "saved for another scene", stiffer);
  refused(path("missing.state"), "cannot open", kScene);
  std::string bytes;
  {
    std::ifstream in(file, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  auto write = [&](const std::string& name, const std::string& content) {
    std::ofstream(path(name), std::ios::binary) << content;
    return path(name);
  };
  std::string flipped = bytes;
  flipped[bytes.size() / 2] ^= 0x10;
  refused(write("flipped.state", flipped), "checksum mismatch", kScene);
  refused(write("short.state", bytes.substr(0, bytes.size() - 9)),
          std::to_string(bytes.size() - 9) + " bytes, this scene's state has " +
              std::to_string(bytes.size()) + " (truncated)",
          kScene);
  refused(write("long.state", bytes + "x"), std::to_string(bytes.size() + 1) + " bytes", kScene);
  refused(write("scene.state", "bodies: []\n"), "not a mass_spring_sim state file", kScene);
  std::string version = bytes;
  version[8] = 7;
  refused(write("version.state", version), "version 7, this build reads version 1", kScene);

  // A safety factor below the range of scenes and live tuning, with a valid checksum: refused
  // naming the field and the value (it used to be taken: set_state accepts (0, 1]).
  World tuned(model_from_yaml(kScene));
  const double marker = 0.8765432101234567;  // a value no other field of the file has
  ASSERT_TRUE(tuned.set_safety_factor(marker));
  const std::string tuned_file = path("tuned.state");
  ASSERT_TRUE(save_state_file(tuned, tuned_file));
  std::string tiny;
  {
    std::ifstream in(tuned_file, std::ios::binary);
    tiny.assign(std::istreambuf_iterator<char>(in), {});
  }
  const std::string at(reinterpret_cast<const char*>(&marker), sizeof marker);
  const std::size_t where = tiny.find(at);
  ASSERT_NE(where, std::string::npos);
  ASSERT_EQ(tiny.find(at, where + 1), std::string::npos);
  const double small = 1e-4;
  tiny.replace(where, sizeof small, reinterpret_cast<const char*>(&small), sizeof small);
  Fnv1a sum;
  sum.bytes(tiny.data(), tiny.size() - 8);
  const std::uint64_t checksum = sum.get();
  tiny.replace(tiny.size() - 8, 8, reinterpret_cast<const char*>(&checksum), 8);
  refused(write("tiny_safety.state", tiny),
          "safety_factor: must be at least 0.001 (the substeps would grow more than 1000 times), "
          "got 0.0001",
          kScene);
}

TEST(SetState, BadInputIsRefusedNamingTheFieldAndChangesNothing) {
  World w(model_from_yaml(kScene));
  w.step_n(20);
  const WorldState good = w.world_state();
  const std::uint64_t before = w.state_hash();
  auto expect_refused = [&](const WorldState& bad, const std::string& message) {
    const Status st = w.set_state(bad);
    EXPECT_FALSE(st.ok) << message;
    EXPECT_EQ(st.message.substr(0, message.size()), message) << st.message;
    EXPECT_EQ(w.state_hash(), before) << message;
  };
  const int n = w.model().node_count();
  WorldState bad = good;
  bad.state.x.resize(3, 5);
  expect_refused(bad, "x: 3 x 5 given, the scene has 3 x " + std::to_string(n));
  bad = good;
  bad.state.v(1, 3) = std::nan("");
  expect_refused(bad, "v(1, 3): not finite");
  bad = good;
  bad.state.target(2, 7) = std::numeric_limits<double>::infinity();
  expect_refused(bad, "target(2, 7): not finite");
  bad = good;
  bad.state.alive[0] = 0;  // node 0 is pinned
  expect_refused(bad, "pinned[0]: node 0 is cut (alive = 0)");
  bad = good;
  bad.state.alive[5] = 0;  // its springs are still alive
  expect_refused(bad, "spring_alive[");
  bad = good;
  bad.state.grabbed[3] = 2;
  expect_refused(bad, "grabbed[3]: must be 0 or 1, got 2");
  bad = good;
  bad.state.spring_alive.pop_back();
  expect_refused(bad, "spring_alive: " + std::to_string(w.model().spring_count() - 1) + " given");
  bad = good;
  bad.time_step_s = 0.0;
  expect_refused(bad, "time_step: must be > 0 s and finite, got 0");
  bad = good;
  bad.state.step = -1;
  expect_refused(bad, "step: must be >= 0, got -1");
  bad = good;
  bad.stiffness_scale.push_back(1.0);
  expect_refused(bad, "stiffness_scale, damping_scale: one per body expected (2)");
  bad = good;
  bad.obstacle_poses[0].linear() *= 2.0;
  expect_refused(bad, "obstacle_poses[0]: not a finite rigid transform");
  bad = good;
  bad.integrator = IntegratorType::kVelocityVerlet;  // carries a_t, none given
  expect_refused(bad, "carried: 0 fields given, velocity_verlet carries 1");
  bad = good;
  bad.safety_factor = 1.5;
  expect_refused(bad, "safety_factor: must be in (0, 1], got 1.5");
  // The good one is taken.
  ASSERT_TRUE(w.set_state(good));
  EXPECT_EQ(w.state_hash(), before);
}

// A value has one range whichever way it comes in: a state file takes exactly what live tuning
// takes and refuses what it refuses, with the same message (checks.h). A stiffness scale above
// the live bound of 1e6 was once loaded from a state file that tuning would have refused.
TEST(SetState, TakesWhatTheLiveSettersTakeAndNoMore) {
  World w(model_from_yaml(kScene));
  w.step_n(20);
  const WorldState good = w.world_state();
  const std::uint64_t before = w.state_hash();
  World live(model_from_yaml(kScene));
  const double inf = std::numeric_limits<double>::infinity();
  for (double k : {-1.0, 0.0, 1e-9, 1.0, 1e6, 1.0000001e6, 2e6, inf, std::nan("")}) {
    for (double d : {-1.0, 0.0, 1e6, 1e7}) {
      WorldState state = good;
      state.stiffness_scale[1] = k;
      state.damping_scale[1] = d;
      const Status loaded = w.set_state(state);
      const Status tuned = live.check_spring_scale("r", k, d);
      EXPECT_EQ(loaded.ok, tuned.ok) << k << " " << d;
      if (!tuned.ok) {
        EXPECT_EQ(loaded.message, tuned.message + " (body 'r')");
        EXPECT_EQ(w.state_hash(), before) << k << " " << d;
      }
      ASSERT_TRUE(w.set_state(good));
    }
  }
  WorldState big = good;
  big.stiffness_scale[0] = 2e6;
  EXPECT_EQ(w.set_state(big).message,
            "stiffness_scale: must be at most 1e+06 (the critical step would shrink more than "
            "1000 times), got 2e+06 (body 'c')");
  for (double c : {-1.0, 0.0, 3.0, inf}) {
    WorldState state = good;
    state.environment_damping_per_s = c;
    const Status loaded = w.set_state(state);
    EXPECT_EQ(loaded.message, live.set_environment_damping(c).message) << c;
    ASSERT_TRUE(w.set_state(good));
  }
  for (double f : {0.0, 1e-4, 1e-3, 0.5, 1.5}) {
    WorldState state = good;
    state.safety_factor = f;
    const Status loaded = w.set_state(state);
    EXPECT_EQ(loaded.message, live.set_safety_factor(f).message) << f;
    ASSERT_TRUE(w.set_state(good));
  }
  for (int i : {0, 1, 1000, 1001}) {
    WorldState state = good;
    state.projective_iterations = i;
    const Status loaded = w.set_state(state);
    EXPECT_EQ(loaded.message, live.set_projective_iterations(i).message) << i;
    ASSERT_TRUE(w.set_state(good));
  }
  for (double dt : {-1e-3, 0.0, 1e-4, inf}) {
    WorldState state = good;
    state.time_step_s = dt;
    const Status loaded = w.set_state(state);
    EXPECT_EQ(loaded.message, live.set_time_step(dt).message) << dt;
    ASSERT_TRUE(w.set_state(good));
  }
  EXPECT_EQ(w.state_hash(), before);
}

}  // namespace
}  // namespace mass_spring_sim
