// Session: a World and what a user's session holds beside it — the nodes held by moving frames
// (attachments), the pause, the events it emits and the replay of recorded ones. No ROS here:
// the node (src/ros/node.cpp) is a thin adapter that turns requests into Session operations and
// SessionEvents into ~events messages, and its tests need no master (test/core/test_session.cpp).
//
// Every change of the world goes through a Session operation; each validates (nothing changes on
// error), applies one Command (below) or a whole new state (a scene, a reset, a state file),
// and emits one SessionEvent with the step at which it was applied and the state hash after it.
// A log of these events, replayed on a Session of the same scene (start_replay), reproduces the
// session bit for bit: a replay applies each recorded event through the same operation as live.
// The time step the loop picks (outer_step) is no outside change: it follows from the outer step
// and the world's state, so a replay picks the same.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "mass_spring_sim/core/checks.h"
#include "mass_spring_sim/core/scene.h"
#include "mass_spring_sim/core/unaligned.h"
#include "mass_spring_sim/core/world.h"

namespace mass_spring_sim {

// Commands: everything a session tells a World between steps (services, interactive-marker
// drags, tf-driven grasps and tools, live parameter changes), as data. apply() is the one place
// where they change a World. A log of (step index, command) replayed on a fresh World of the
// same scene, each command applied when the world reaches its step, reproduces the session bit
// for bit (World::state_hash), because a World is deterministic: the same state and the same
// operation give the same bits, on any thread count.

struct Command {
  enum class Type {
    kPin,                 // body, nodes, positions (empty, or one per node: move the pins)
    kUnpin,               // body, nodes
    kGrab,                // body, nodes, positions (one target per node)
    kRelease,             // body, nodes
    kCut,                 // body, nodes
    kReset,               // -
    kSetIntegrator,       // name
    kObstaclePose,        // name (the obstacle), pose
    kSpringScale,         // body, values = {stiffness_scale, damping_scale}
    kEnvironmentDamping,  // values = {c [1/s]}
    kSafetyFactor,        // values = {factor}
  };
  Command() = default;
  Command(Type t, std::string b, std::vector<int> n = {}, std::vector<Eigen::Vector3d> p = {})
      : type(t), body(std::move(b)), nodes(std::move(n)), positions(std::move(p)) {}

  Type type = Type::kPin;
  std::string body;
  std::vector<int> nodes;                  // local node indices of `body`
  std::vector<Eigen::Vector3d> positions;  // [m]
  std::string name;
  Pose3d pose = Pose3d::Identity();  // unaligned: the same layout under every flag (unaligned.h)
  std::vector<double> values;
};

// "pin", "unpin", "grab", "release", "cut", "reset", "set_integrator", "obstacle_pose",
// "spring_scale", "environment_damping", "safety_factor".
const char* command_name(Command::Type type);
// Name -> type; false for a name that is no command (e.g. an outcome such as "tear").
bool parse_command(const std::string& name, Command::Type* type);

struct CommandResult {
  Status status;
  int springs_removed = 0;  // kCut
};

// Validates through the World (nothing changes on error) and applies.
CommandResult apply(World& world, const Command& command);

// One thing that happened to the session (the node publishes it as a mass_spring_sim/Event, whose
// msg/Event.msg says what each field holds for each `what`).
struct SessionEvent {
  std::uint32_t seq = 0;  // 0, 1, 2, ... in the order emitted: a gap is a lost event
  std::string what;       // command_name(), or attach, detach, load_scene, load_state, tear, ...
  std::string body;
  std::vector<int> nodes;
  std::vector<Eigen::Vector3d> targets;  // [m]
  std::vector<double> values;
  std::string detail;
  std::int64_t step = 0;         // the world's step when it was applied
  double sim_time_s = 0.0;       // the world's simulated time when it was applied
  std::uint64_t state_hash = 0;  // World::state_hash right after it
};

// What a recorded event asks a replay to do.
enum class EventKind {
  kCommand,  // a Command (rebuilt exactly: attach -> grab, detach -> release)
  kScene,    // load_scene / load_state (the path in detail)
  kOutcome,  // instability, tear: the replay must produce it itself
  kNone,     // pause, resume, step, save_state, replay: nothing to apply
};
// Classifies `e` and, for a command, rebuilds it. A malformed command event (obstacle_pose
// without its 12 values) gives kNone and an error.
EventKind classify(const SessionEvent& e, Command* command, std::string* error);

// Builds the world of the scene file `file` within `limits` (`path`: the name the user gave, for
// messages). An empty scene is refused. `*world` is only set on success.
Status build_world(const std::string& path, const std::string& file, const SceneLimits& limits,
                   std::unique_ptr<World>* world);

// A frame's pose now, in the world's frame; false with *error when it is not available.
using FrameLookup =
    std::function<bool(const std::string& frame, Eigen::Isometry3d* pose, std::string* error)>;

// Nodes held by a moving frame: node k of `nodes` is grabbed at pose(frame) * offsets[k] [m]
// (offsets in the frame's coordinates) at every follow().
struct Attachment {
  std::string body;
  std::vector<int> nodes;  // local node indices
  std::vector<Eigen::Vector3d> offsets;
  std::string frame_id;
  double detach_force_n = 0.0;  // > 0: released when the nodes' load exceeds it
};

// What a new or reset world means for what observes it (markers, interactive markers, tuning).
enum class WorldChange {
  kScene,  // another World (load_scene): everything built from the old one is rebuilt
  kReset,  // the scene's initial state again
  kState,  // a state file loaded
};

struct SessionHooks {
  // Every event, in order, once applied (seq and state_hash set).
  std::function<void(const SessionEvent&)> event;
  // After the world was replaced or its state set back.
  std::function<void(WorldChange)> world_changed;
  // load_scene's path -> the checked file to build (the caller's access rules).
  std::function<Status(const std::string& path, std::string* file)> scene_file;
  // A state file's path -> the checked file to read (write false) or write.
  std::function<Status(const std::string& path, bool write, std::string* file)> state_file;
};

// One outer step of the loop.
struct OuterStep {
  int substeps = 0;     // steps it was split into
  int steps_taken = 0;  // good steps (fewer: unstable, rolled back; or stopped)
  bool unstable = false;
  double advanced_s = 0.0;  // simulated seconds it advanced
  std::string error;        // the time step could not be set (the step went on with the old)
};

class Session {
 public:
  // `scene_path`: the scene's name for events and messages; `limits` also bound load_scene.
  Session(std::unique_ptr<World> world, std::string scene_path, SceneLimits limits,
          SessionHooks hooks, bool paused = false);

  const World& world() const { return *world_; }
  const std::string& scene_path() const { return scene_path_; }
  bool paused() const { return paused_; }
  const std::vector<Attachment>& attachments() const { return attachments_; }
  std::int64_t recoveries() const { return recoveries_; }
  const std::string& last_recovery() const { return last_recovery_; }

  // --- operations: each validates, applies and emits its event; nothing changes on error ------
  // A Command; `detail` (for people) is appended to the event's.
  CommandResult execute(const Command& command, const std::string& detail = {});
  Status reset();
  Status load_scene(const std::string& path);
  Status load_state(const std::string& path);
  Status save_state(const std::string& path);
  void set_paused(bool paused);
  // An event that applies nothing (what: step, for people and recorders).
  void note(const std::string& what, const std::string& detail);
  // Grabs `nodes` of `body` where they are and holds them at their offsets in `frame_id`
  // (looked up now); on the log as "attach", a grab at the targets.
  Status attach(const std::string& body, const std::vector<int>& nodes, const std::string& frame_id,
                double detach_force_n, const FrameLookup& lookup);
  // Releases the attached nodes of `body` in `nodes` (all of its attached nodes when empty); on
  // the log as "detach", a release of the nodes still grabbed. Error: none matches.
  Status detach(const std::string& body, const std::vector<int>& nodes);
  // The live operations above are refused while a replay runs (it would no longer be one):
  // an error with the replay's message, or success.
  Status refused_during_replay() const;

  // --- the loop ---------------------------------------------------------------------------------
  // Obstacles with a frame and attached nodes follow their frames (one command each that
  // moved); an attachment whose load exceeds its detach force lets go. Returns the warnings
  // (frames not available), one per obstacle or attachment.
  std::vector<std::string> follow(const FrameLookup& lookup);
  // Steps the world by `outer_step_s` in substeps (below the safety factor times the critical
  // step, or the scene's fixed step), in pieces up to the next blow-up check so that `stop`
  // (asked between pieces) ends even a long one; tears and an instability (rolled back,
  // recovered) are emitted.
  OuterStep outer_step(double outer_step_s, const std::function<bool()>& stop);
  int substeps(double outer_step_s) const;

  // --- replay -----------------------------------------------------------------------------------
  // Takes the recorded events (`name`, the bag's, for messages). Error: none, or a gap in seq.
  Status start_replay(std::vector<SessionEvent> events, const std::string& name);
  bool replaying() const { return replay_active_; }
  // Before each outer step: applies the recorded events due at the world's step, in recorded
  // order, each checked against its recorded state hash; an outcome waits until the replay
  // produces it. At the end, or on a divergence, the session pauses and emits "replay" with
  // what happened ("replay done: ..." or "replay diverged: ...").
  void replay_due();

 private:
  // Applies `command`; on success emits it as `what` (command_name() when empty) with `detail`
  // appended to its own, or (`recorded`: a replay's) with exactly the recorded detail.
  CommandResult apply_and_emit(const Command& command, const std::string& what,
                               const std::string& detail, bool recorded = false);
  SessionEvent event_now(const std::string& what, const std::string& detail) const;
  void emit(SessionEvent event);
  void changed(WorldChange change);
  void recover();
  void report_tears();
  // Whether local node `node` of `body` is grabbed now (a node cut since it was attached is not).
  bool still_grabbed(const std::string& body, int node) const;
  // Drops the attached nodes for which `drop` holds, and attachments left empty.
  void drop_attached(const std::function<bool(const Attachment&, int node)>& drop);
  Status replay_event(EventKind kind, const Command& command, const SessionEvent& e);
  void replay_outcome(const SessionEvent& produced);
  void end_replay(const std::string& how);

  std::unique_ptr<World> world_;
  std::string scene_path_;
  SceneLimits limits_;
  SessionHooks hooks_;
  bool scene_fixed_dt_ = false;  // the scene fixed dt: kept, substeps = outer / dt
  bool paused_ = false;
  std::vector<Attachment> attachments_;
  std::uint32_t seq_ = 0;
  std::int64_t recoveries_ = 0;
  std::string last_recovery_;

  std::vector<SessionEvent> replay_events_;
  std::string replay_name_;
  std::size_t replay_next_ = 0;
  std::size_t replay_applied_ = 0;
  bool replay_active_ = false;
  bool applying_recorded_ = false;  // a recorded event is being applied: not refused
};

}  // namespace mass_spring_sim
