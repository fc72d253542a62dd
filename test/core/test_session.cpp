// The Session (core/session.h) without ROS: each operation emits one event at the step it was
// applied with the hash after it, and a refused one emits nothing and changes nothing; a
// recorded session (drags, pins, cuts, a frame-held grasp that lets go, an integrator switch, a
// tear, a reset, a state file, another scene, an instability) replays bit for bit on a fresh
// Session, event by event; a one-ulp change is reported at the event it changes; live operations
// are refused while a replay runs; a gap in the recording is refused.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>

#include "mass_spring_sim/core/session.h"
#include "test_util.h"

namespace mass_spring_sim {
namespace {

using test::model_from_yaml;

// A cloth that tears where it is dragged hard, beside a rope held by a frame.
const char* kScene = R"(
environment_damping: 0.4
bodies:
  - {name: c, type: cloth, rows: 8, cols: 8, size: [0.4, 0.4], origin: [0, 0, 1], mass: 0.1,
     stiffness: 200, damping: 0.01, tear_strain: 0.5, pinned: [0, 7]}
  - {name: r, type: rope, nodes: 6, start: [1, 0, 1], end: [1, 0, 0.5], mass: 0.03,
     stiffness: 80, pinned: [0]})";

// The rope of test/ros/scenes/unstable_rope.yaml: its fixed step is about 3x its critical step.
const char* kUnstable = R"(
environment_damping: 0.0
time_step: 0.03
bodies:
  - {name: rope, type: rope, nodes: 11, start: [0, 0, 1], end: [1, 0, 1], node_mass: 0.01,
     stiffness: 100, damping: 0.0, pinned: [0]})";

constexpr double kOuterS = 0.01;

// A Session of kScene with files in a temporary directory and frames set by the test.
class SessionTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("mss_session_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
            "_" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::create_directories(dir_);
    write("scene.yaml", kScene);
    write("unstable.yaml", kUnstable);
    session_ = make_session(kScene);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  void write(const std::string& name, const std::string& text) {
    std::ofstream(dir_ / name) << text;
  }
  std::unique_ptr<Session> make_session(const std::string& yaml) {
    SessionHooks hooks;
    hooks.event = [this](const SessionEvent& e) { events_.push_back(e); };
    hooks.world_changed = [this](WorldChange c) { changes_.push_back(c); };
    hooks.scene_file = [this](const std::string& path, std::string* file) {
      *file = (dir_ / path).string();
      return std::filesystem::exists(*file) ? Status::success()
                                            : Status::error("no scene '" + path + "'");
    };
    hooks.state_file = [this](const std::string& path, bool, std::string* file) {
      *file = (dir_ / path).string();
      return Status::success();
    };
    return std::make_unique<Session>(std::make_unique<World>(model_from_yaml(yaml)), "scene.yaml",
                                     SceneLimits{}, std::move(hooks));
  }
  FrameLookup lookup() {
    return [this](const std::string& frame, Eigen::Isometry3d* pose, std::string* error) {
      const auto it = frames_.find(frame);
      if (it == frames_.end()) {
        *error = "frame '" + frame + "' not available";
        return false;
      }
      *pose = it->second;
      return true;
    };
  }
  void steps(Session& s, int outer) {
    for (int k = 0; k < outer; ++k) s.outer_step(kOuterS, nullptr);
  }
  // What the live user does: every kind of operation, with events of every kind.
  void record(Session& s) {
    steps(s, 5);
    ASSERT_TRUE(s.execute(Command{Command::Type::kPin, "c", {63}, {{0.4, 0.4, 0.95}}}).status);
    for (int k = 1; k <= 4; ++k) {  // a drag that tears the cloth
      const Eigen::Vector3d target(0.2, -0.2 * k, 1.0 - 0.1 * k);
      ASSERT_TRUE(s.execute(Command{Command::Type::kGrab, "c", {3}, {target}}).status);
      steps(s, 3);
    }
    ASSERT_TRUE(s.execute(Command{Command::Type::kRelease, "c", {3}, {}}).status);
    frames_["tool"] = Eigen::Isometry3d(Eigen::Translation3d(1.0, 0.0, 0.5));
    ASSERT_TRUE(s.attach("r", {4, 5}, "tool", 0.0, lookup()));
    for (int k = 1; k <= 3; ++k) {  // the frame moves; the nodes follow
      frames_["tool"] = Eigen::Translation3d(1.0 + 0.05 * k, 0.0, 0.5) *
                        Eigen::AngleAxisd(0.2 * k, Eigen::Vector3d::UnitZ());
      s.follow(lookup());
      steps(s, 2);
    }
    ASSERT_TRUE(s.execute(Command{Command::Type::kCut, "r", {5}, {}}).status);
    s.follow(lookup());  // the cut node leaves the attachment
    ASSERT_TRUE(s.detach("r", {}));
    Command integrator;
    integrator.type = Command::Type::kSetIntegrator;
    integrator.name = "velocity_verlet";
    ASSERT_TRUE(s.execute(integrator).status);
    steps(s, 4);
    ASSERT_TRUE(s.save_state("saved.state"));
    steps(s, 3);
    ASSERT_TRUE(s.load_state("saved.state"));
    steps(s, 2);
    ASSERT_TRUE(s.reset());
    steps(s, 3);
    ASSERT_TRUE(s.load_scene("unstable.yaml"));
    steps(s, 300);  // unstable within a few blow-up checks: rolled back, recovered
    ASSERT_EQ(s.recoveries(), 1);
  }
  // Replays `recorded` on a fresh Session of kScene, stepping like the live loop.
  std::vector<SessionEvent> replay(std::vector<SessionEvent> recorded) {
    std::unique_ptr<Session> again = make_session(kScene);
    events_.clear();
    EXPECT_TRUE(again->start_replay(std::move(recorded), "recorded"));
    for (int k = 0; k < 10000 && again->replaying(); ++k) {
      again->replay_due();
      if (again->replaying()) again->outer_step(kOuterS, nullptr);
    }
    EXPECT_FALSE(again->replaying());
    return events_;
  }
  static std::vector<SessionEvent> applied(const std::vector<SessionEvent>& events) {
    std::vector<SessionEvent> out;
    for (const SessionEvent& e : events) {
      Command c;
      std::string error;
      if (classify(e, &c, &error) != EventKind::kNone) out.push_back(e);
    }
    return out;
  }

  std::filesystem::path dir_;
  std::unique_ptr<Session> session_;
  std::vector<SessionEvent> events_;
  std::vector<WorldChange> changes_;
  std::map<std::string, Eigen::Isometry3d> frames_;
};

TEST_F(SessionTest, AnOperationEmitsOneEventAtItsStepWithTheHashAfterARefusalNone) {
  steps(*session_, 3);
  const std::int64_t step = session_->world().state().step;
  ASSERT_GT(step, 0);
  ASSERT_TRUE(session_->execute(Command{Command::Type::kCut, "c", {9}, {}}).status);
  ASSERT_EQ(events_.size(), 1u);
  EXPECT_EQ(events_[0].what, "cut");
  EXPECT_EQ(events_[0].seq, 0u);
  EXPECT_EQ(events_[0].step, step);
  EXPECT_EQ(events_[0].nodes, std::vector<int>{9});
  EXPECT_EQ(events_[0].detail, "springs_removed=4");  // an inner node of a quad cloth
  EXPECT_EQ(events_[0].state_hash, session_->world().state_hash());

  const std::uint64_t hash = session_->world().state_hash();
  const Status st = session_->execute(Command{Command::Type::kPin, "nobody", {0}, {}}).status;
  EXPECT_FALSE(st);
  EXPECT_NE(st.message.find("nobody"), std::string::npos) << st.message;
  EXPECT_EQ(session_->attach("c", {1, 1}, "tool", 0.0, lookup()).message,
            "frame 'tool' not available");
  frames_["tool"] = Eigen::Isometry3d::Identity();
  EXPECT_EQ(session_->attach("c", {1, 1}, "tool", 0.0, lookup()).message, "node 1 given twice");
  EXPECT_EQ(session_->attach("c", {9}, "tool", 0.0, lookup()).message, "node 9 of 'c' is cut");
  EXPECT_EQ(session_->attach("c", {1}, "tool", -1.0, lookup()).message,
            "detach_force: must be >= 0 N and finite (0: never), got -1.000000");
  EXPECT_EQ(session_->detach("r", {}).message, "no attached node of 'r' matches");
  EXPECT_EQ(session_->load_scene("missing.yaml").message, "no scene 'missing.yaml'");
  EXPECT_EQ(events_.size(), 1u);
  EXPECT_EQ(session_->world().state_hash(), hash);
  EXPECT_TRUE(session_->attachments().empty());
}

TEST_F(SessionTest, AFrameHoldsItsNodesAndLetsGoAboveItsDetachForce) {
  frames_["tool"] = Eigen::Isometry3d(Eigen::Translation3d(1.0, 0.0, 0.5));
  const Eigen::Vector3d x5 = session_->world().state().x.col(64 + 5);
  ASSERT_TRUE(session_->attach("r", {5}, "tool", 0.5, lookup()));
  ASSERT_EQ(session_->attachments().size(), 1u);
  EXPECT_EQ(events_.back().what, "attach");
  EXPECT_EQ(events_.back().detail, "tool");
  // The frame turns a quarter about z and moves up: the node's target is pose * offset.
  const Eigen::Isometry3d pose =
      Eigen::Translation3d(1.0, 0.0, 0.6) * Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ());
  frames_["tool"] = pose;
  session_->follow(lookup());
  const Eigen::Vector3d expected = pose * (x5 - Eigen::Vector3d(1.0, 0.0, 0.5));
  EXPECT_EQ(events_.back().what, "grab");
  EXPECT_EQ(session_->world().state().target.col(64 + 5), expected);
  const std::size_t count = events_.size();
  session_->follow(lookup());  // a still frame costs no event
  EXPECT_EQ(events_.size(), count);
  // Held 0.1 m above where it hangs, the rope's end pulls on it with more than 0.5 N.
  steps(*session_, 20);
  session_->follow(lookup());
  EXPECT_EQ(events_.back().what, "detach");
  EXPECT_EQ(events_.back().nodes, std::vector<int>{5});
  EXPECT_EQ(events_.back().detail.rfind("detach_force exceeded: |f| = ", 0), 0u)
      << events_.back().detail;
  EXPECT_TRUE(session_->attachments().empty());
  EXPECT_FALSE(session_->world().state().grabbed[64 + 5]);
}

TEST_F(SessionTest, ARecordedSessionReplaysBitForBitEventByEvent) {
  record(*session_);
  const std::vector<SessionEvent> recorded = events_;
  const std::vector<SessionEvent> live = applied(recorded);
  std::map<std::string, int> kinds;
  for (const SessionEvent& e : live) ++kinds[e.what];
  for (const char* what : {"pin", "grab", "release", "tear", "attach", "cut", "detach",
                           "set_integrator", "load_state", "reset", "load_scene", "instability"})
    EXPECT_GT(kinds[what], 0) << what << " is not in the recording";
  EXPECT_EQ(changes_, (std::vector<WorldChange>{WorldChange::kState, WorldChange::kReset,
                                                WorldChange::kScene}));

  const std::vector<SessionEvent> replayed = replay(recorded);
  ASSERT_FALSE(replayed.empty());
  const SessionEvent& end = replayed.back();
  EXPECT_EQ(end.what, "replay");
  EXPECT_EQ(end.detail.rfind("replay done: " + std::to_string(recorded.size()) + " of " +
                                 std::to_string(recorded.size()) + " events",
                             0),
            0u)
      << end.detail;
  const std::vector<SessionEvent> again = applied(replayed);
  ASSERT_EQ(again.size(), live.size());
  for (std::size_t k = 0; k < live.size(); ++k) {
    EXPECT_EQ(again[k].what, live[k].what) << k;
    EXPECT_EQ(again[k].step, live[k].step) << k;
    EXPECT_EQ(again[k].detail, live[k].detail) << k;
    EXPECT_EQ(again[k].state_hash, live[k].state_hash) << k << " " << live[k].what;
  }
  EXPECT_EQ(end.state_hash, live.back().state_hash);
}

TEST_F(SessionTest, AOneUlpChangeIsReportedAtTheEventItChanges) {
  record(*session_);
  std::vector<SessionEvent> recorded = events_;
  std::size_t k = 0;
  int grabs = 0;
  while (k < recorded.size() && !(recorded[k].what == "grab" && ++grabs == 2)) ++k;
  ASSERT_LT(k, recorded.size());
  Eigen::Vector3d& target = recorded[k].targets[0];
  target.x() = std::nextafter(target.x(), 1.0);
  const std::vector<SessionEvent> replayed = replay(recorded);
  ASSERT_FALSE(replayed.empty());
  const std::string expected = "replay diverged: after event " + std::to_string(k) +
                               " 'grab' at step " + std::to_string(recorded[k].step) +
                               " the state hash is ";
  EXPECT_EQ(replayed.back().detail.rfind(expected, 0), 0u) << replayed.back().detail;
}

TEST_F(SessionTest, LiveOperationsAreRefusedWhileAReplayRuns) {
  steps(*session_, 2);
  ASSERT_TRUE(session_->execute(Command{Command::Type::kPin, "c", {10}, {}}).status);
  std::unique_ptr<Session> again = make_session(kScene);
  ASSERT_TRUE(again->start_replay(events_, "recorded"));
  const std::uint64_t hash = again->world().state_hash();
  const std::string refusal =
      "replaying a recorded session (~replay): commands are refused until it ends";
  frames_["tool"] = Eigen::Isometry3d::Identity();
  EXPECT_EQ(again->execute(Command{Command::Type::kCut, "c", {9}, {}}).status.message, refusal);
  EXPECT_EQ(again->reset().message, refusal);
  EXPECT_EQ(again->attach("c", {1}, "tool", 0.0, lookup()).message, refusal);
  EXPECT_EQ(again->detach("c", {}).message, refusal);
  EXPECT_EQ(again->load_scene("scene.yaml").message, refusal);
  EXPECT_EQ(again->load_state("saved.state").message, refusal);
  EXPECT_EQ(again->world().state_hash(), hash);
  // Stepped on by the loop, the recorded pin is applied at its step; then commands are taken.
  while (again->replaying()) {
    again->replay_due();
    if (again->replaying()) again->outer_step(kOuterS, nullptr);
  }
  EXPECT_TRUE(again->paused());
  EXPECT_TRUE(again->world().state().pinned[10]);
  EXPECT_TRUE(again->execute(Command{Command::Type::kCut, "c", {9}, {}}).status);
}

TEST_F(SessionTest, ARecordingWithAGapIsRefused) {
  steps(*session_, 1);
  for (int node : {10, 11, 12})
    ASSERT_TRUE(session_->execute(Command{Command::Type::kPin, "c", {node}, {}}).status);
  std::vector<SessionEvent> recorded = events_;
  recorded.erase(recorded.begin() + 1);
  EXPECT_EQ(session_->start_replay(recorded, "cut.bag").message,
            "~replay: 'cut.bag': events missing (seq 0 is followed by 2)");
  EXPECT_EQ(session_->start_replay({}, "empty.bag").message,
            "~replay: 'empty.bag': no events to replay");
  EXPECT_FALSE(session_->replaying());
}

}  // namespace
}  // namespace mass_spring_sim
