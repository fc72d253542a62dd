// Fuzz test of mass_spring_node (rostest fuzz_node.test): random and malformed requests to every
// service and to the dynamic_reconfigure servers, and random interactive-marker feedback, all at
// once, while everything the node publishes is watched for NaN and Inf. Then, with the world
// paused, invalid requests of every kind must change nothing, and ~nearest_node must really
// answer the nearest node. Finally the node must still be alive and a valid request must work.
//
// Every request is judged. The generator knows which requests it built invalid and which field
// is at fault (the first one the node checks, in the node's own order): such a request must be
// refused with a message that names that field. A request built valid may succeed or be refused
// for a reason of state only (the node was cut, the scene is the other one, nothing is grabbed,
// not paused...): the known state refusals are listed, any other refusal is a defect.
//
// C++ rather than rospy so that ~10^5 service calls fit in a few minutes: each service has its
// own thread with a persistent connection, and feedback is published from another thread at a
// fixed rate (below what the node's loop drains per iteration, so the server's queue of 100 does
// not drop much). Counts come from private parameters (fuzz_node.test):
//   ~requests_per_service (10000), ~requests_new (2000: ~save_state, ~load_state, ~tuning,
//   ~tuning/<body>), ~sequential (200 invalid requests per service, paused), ~feedback (100000),
//   ~feedback_rate [Hz] (5000), ~seed (1)
// Every value is drawn from a seeded generator: a failing run repeats with the same ~seed (up to
// thread interleaving).
#include <dynamic_reconfigure/Config.h>
#include <dynamic_reconfigure/Reconfigure.h>
#include <geometry_msgs/WrenchStamped.h>
#include <gtest/gtest.h>
#include <ros/callback_queue.h>
#include <ros/package.h>
#include <ros/ros.h>
#include <rosgraph_msgs/Log.h>
#include <std_srvs/SetBool.h>
#include <std_srvs/Trigger.h>
#include <tf2_msgs/TFMessage.h>
#include <visualization_msgs/InteractiveMarkerFeedback.h>
#include <visualization_msgs/InteractiveMarkerInit.h>
#include <visualization_msgs/InteractiveMarkerUpdate.h>
#include <visualization_msgs/MarkerArray.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <climits>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <mutex>
#include <random>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "mass_spring_sim/Attach.h"
#include "mass_spring_sim/Cut.h"
#include "mass_spring_sim/Detach.h"
#include "mass_spring_sim/Event.h"
#include "mass_spring_sim/Grab.h"
#include "mass_spring_sim/LoadScene.h"
#include "mass_spring_sim/LoadState.h"
#include "mass_spring_sim/NearestNode.h"
#include "mass_spring_sim/Pin.h"
#include "mass_spring_sim/Release.h"
#include "mass_spring_sim/SaveState.h"
#include "mass_spring_sim/SetIntegrator.h"
#include "mass_spring_sim/State.h"
#include "mass_spring_sim/Step.h"

namespace mss = mass_spring_sim;
using dynamic_reconfigure::Reconfigure;
using visualization_msgs::InteractiveMarkerFeedback;

namespace {

const std::string kNode = "/mass_spring_node";
// The scenes the fuzzer loads: the default cloth (one body, 400 nodes) and the cube (125). An
// index outside 0..399 is out of range in both; one inside may be out of range in the cube.
constexpr int kMaxNodes = 400;
constexpr double kMaxCoordinateM = 1e9;  // World: positions finite and within 1e9 m
constexpr double kMaxSpringScale = 1e6;  // World: stiffness_scale, damping_scale at most 1e6

// --- random values, biased towards the edges --------------------------------------------------

class Random {
 public:
  explicit Random(std::uint64_t seed) : gen_(seed) {}

  int below(int n) { return std::uniform_int_distribution<int>(0, n - 1)(gen_); }
  bool chance(double p) { return std::uniform_real_distribution<double>(0.0, 1.0)(gen_) < p; }
  double uniform(double a, double b) { return std::uniform_real_distribution<double>(a, b)(gen_); }
  template <class T>
  const T& pick(const std::vector<T>& v) {
    return v[static_cast<std::size_t>(below(static_cast<int>(v.size())))];
  }

  // A coordinate or physical value: usually plausible (|v| <~ scale), else an edge case.
  double value(double scale) {
    constexpr double kInf = std::numeric_limits<double>::infinity();
    switch (below(20)) {
      case 0: return std::numeric_limits<double>::quiet_NaN();
      case 1: return -std::numeric_limits<double>::quiet_NaN();
      case 2: return kInf;
      case 3: return -kInf;
      case 4: return std::numeric_limits<double>::max();
      case 5: return -std::numeric_limits<double>::max();
      case 6: return 1e300;
      case 7: return std::numeric_limits<double>::denorm_min();
      case 8: return -0.0;
      case 9: return 0.0;
      case 10: return uniform(-1e9, 1e9);
      case 11: return uniform(-1e15, 1e15);
      default: return uniform(-scale, scale);
    }
  }

  // A node index: mostly inside a cloth or cube, else the int edges.
  int index() {
    switch (below(10)) {
      case 0: return -1;
      case 1: return INT_MIN;
      case 2: return INT_MAX;
      case 3: return 400;
      case 4: return std::uniform_int_distribution<int>(INT_MIN, INT_MAX)(gen_);
      default: return below(400);
    }
  }

  std::vector<int> indices() {
    std::size_t n = 0;
    switch (below(12)) {
      case 0: n = 0; break;
      case 1: n = 20 + static_cast<std::size_t>(below(200)); break;
      case 2: n = chance(0.02) ? 100000 : 1000; break;  // enormous, now and then
      default: n = 1 + static_cast<std::size_t>(below(4)); break;
    }
    std::vector<int> out(n);
    // Mostly valid indices with an edge case among them, or all valid.
    const bool all_valid = chance(0.5);
    for (int& i : out) i = all_valid ? below(400) : index();
    return out;
  }

  std::string bytes(std::size_t n) {
    std::string s(n, ' ');
    for (char& c : s) c = static_cast<char>(below(256));
    return s;
  }

  // A body or frame name: known ones, near misses and garbage.
  std::string name(const std::vector<std::string>& known) {
    switch (below(12)) {
      case 0: return "";
      case 1: return bytes(static_cast<std::size_t>(1 + below(16)));
      case 2: return std::string(10000, 'a');
      case 3: return pick(known) + "\n";
      case 4: return std::string("cloth\0cube", 10);
      case 5: return "/";
      default: return pick(known);
    }
  }

  geometry_msgs::Point point(double scale) {
    geometry_msgs::Point p;
    // Usually all three plausible (a valid request), else one edge case somewhere.
    if (chance(0.4)) {
      p.x = uniform(-scale, scale);
      p.y = uniform(-scale, scale);
      p.z = uniform(-scale, scale);
    } else {
      p.x = value(scale);
      p.y = value(scale);
      p.z = value(scale);
    }
    return p;
  }

  geometry_msgs::Quaternion quaternion() {
    geometry_msgs::Quaternion q;
    switch (below(6)) {
      case 0: q.x = value(1); q.y = value(1); q.z = value(1); q.w = value(1); break;
      case 1: q.w = 0.0; break;                                  // all zero
      case 2: q.x = uniform(-5, 5); q.w = uniform(-5, 5); break;  // not normalised
      default: q.w = 1.0; break;
    }
    return q;
  }

 private:
  std::mt19937_64 gen_;
};

// --- the watch: NaN and Inf in everything the node publishes ----------------------------------

bool finite(double v) { return std::isfinite(v); }
bool finite(const geometry_msgs::Point& p) { return finite(p.x) && finite(p.y) && finite(p.z); }
bool finite(const geometry_msgs::Vector3& p) { return finite(p.x) && finite(p.y) && finite(p.z); }
bool finite(const geometry_msgs::Quaternion& q) {
  return finite(q.x) && finite(q.y) && finite(q.z) && finite(q.w);
}
bool finite(const geometry_msgs::Pose& p) { return finite(p.position) && finite(p.orientation); }
bool finite(const std_msgs::ColorRGBA& c) {
  return std::isfinite(c.r) && std::isfinite(c.g) && std::isfinite(c.b) && std::isfinite(c.a);
}
bool finite(const visualization_msgs::Marker& m);
bool finite(const visualization_msgs::InteractiveMarker& im);
bool finite(const visualization_msgs::InteractiveMarkerPose& p);
template <class T>
bool all_finite(const std::vector<T>& v) {
  for (const T& x : v)
    if (!finite(x)) return false;
  return true;
}
bool finite(const visualization_msgs::Marker& m) {
  return finite(m.pose) && finite(m.scale) && finite(m.color) && all_finite(m.points) &&
         all_finite(m.colors);
}
bool finite(const visualization_msgs::InteractiveMarker& im) {
  if (!finite(im.pose) || !std::isfinite(im.scale)) return false;
  for (const auto& c : im.controls) {
    if (!finite(c.orientation) || !all_finite(c.markers)) return false;
  }
  return true;
}
bool finite(const visualization_msgs::InteractiveMarkerPose& p) { return finite(p.pose); }

// Its subscriptions run on its own queue and spinner, stopped (threads joined) before the
// subscribers and counters go away: no callback can run on a destroyed Watch. The queues are
// deep enough that nothing is dropped on our side, and ~state and ~events (whose header.seq
// counts every publication) are checked for gaps: a NaN cannot hide in a lost message.
class Watch {
 public:
  Watch() : spinner_(2, &queue_) {
    nh_.setCallbackQueue(&queue_);
    subs_.push_back(nh_.subscribe(kNode + "/state", 2000, &Watch::on_state, this));
    subs_.push_back(nh_.subscribe(kNode + "/markers", 200, &Watch::on_markers, this));
    subs_.push_back(nh_.subscribe(kNode + "/events", 50000, &Watch::on_event, this));
    subs_.push_back(nh_.subscribe("/tf", 2000, &Watch::on_tf, this));
    subs_.push_back(nh_.subscribe(kNode + "/interaction/update", 2000, &Watch::on_update, this));
    subs_.push_back(nh_.subscribe(kNode + "/interaction/update_full", 200, &Watch::on_init, this));
    subs_.push_back(nh_.subscribe("/rosout", 20000, &Watch::on_log, this));
    spinner_.start();
  }
  ~Watch() {
    spinner_.stop();
    for (ros::Subscriber& sub : subs_) sub.shutdown();
  }
  Watch(const Watch&) = delete;
  Watch& operator=(const Watch&) = delete;

  // Subscribes ~reaction/<body>/{pins,grab} of every body seen on ~state so far (called from the
  // main thread: subscribing inside a callback is allowed, but kept out of the hot path).
  void follow_reactions() {
    std::set<std::string> names;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      names = bodies_;
    }
    for (const std::string& b : names) {
      if (reaction_bodies_.count(b)) continue;
      reaction_bodies_.insert(b);
      for (const char* kind : {"pins", "grab"}) {
        try {
          subs_.push_back(nh_.subscribe<geometry_msgs::WrenchStamped>(
              kNode + "/reaction/" + b + "/" + kind, 2000,
              [this](const geometry_msgs::WrenchStamped::ConstPtr& w) {
                count("reaction", finite(w->wrench.force) && finite(w->wrench.torque));
              }));
        } catch (const ros::InvalidNameException&) {
          // A body name that is not a valid topic name: the node advertises nothing for it.
        }
      }
    }
  }

  std::map<std::string, std::int64_t> received() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return received_;
  }
  std::int64_t received(const std::string& topic) const {
    std::lock_guard<std::mutex> lock(mutex_);
    const auto it = received_.find(topic);
    return it == received_.end() ? 0 : it->second;
  }
  std::map<std::string, std::int64_t> bad() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return bad_;
  }
  // Messages missing between two received ones (header.seq), and ones out of order.
  std::map<std::string, std::int64_t> gaps() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return gaps_;
  }
  std::int64_t infinite_critical_steps() const { return infinite_dt_cr_; }
  mss::State::ConstPtr last_state() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return last_state_;
  }
  // The scene in force as ~events tells it: the scene loads seen so far, and the body of the
  // last scene loaded (config/cloth.yaml and config/cube.yaml have one body each, named like
  // the file; "" for another scene), or before any load the start scene's body (first ~state).
  struct SceneSeen {
    std::int64_t loads = 0;
    std::string body;
  };
  SceneSeen scene() const {
    std::lock_guard<std::mutex> lock(mutex_);
    const std::int64_t loads = static_cast<std::int64_t>(loaded_bodies_.size());
    return {loads, loads > 0 ? loaded_bodies_.back() : start_body_};
  }
  // Whether one of the scene loads after the first `loads` loaded a scene with `body` (`with`)
  // or without it, waiting up to `timeout_s` for its ~events message (which comes a moment
  // after the node swapped the worlds and the ~tuning/<body> servers).
  bool loaded_since(std::int64_t loads, bool with, const std::string& body,
                    double timeout_s) const {
    const ros::WallTime until = ros::WallTime::now() + ros::WallDuration(timeout_s);
    for (;;) {
      {
        std::lock_guard<std::mutex> lock(mutex_);
        for (std::size_t k = static_cast<std::size_t>(loads); k < loaded_bodies_.size(); ++k)
          if ((loaded_bodies_[k] == body) == with) return true;
      }
      if (ros::WallTime::now() >= until) return false;
      ros::WallDuration(0.005).sleep();
    }
  }

  // "<server> rejected: <field>" -> how many such warnings the node logged.
  std::map<std::string, std::int64_t> rejections() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return rejections_;
  }

  // A ~state published after this call (paused: one of the world as it is now).
  mss::State::ConstPtr fresh_state(double timeout_s = 5.0) const {
    mss::State::ConstPtr now = last_state();
    const std::uint32_t seq = now ? now->header.seq : 0;
    const ros::WallTime until = ros::WallTime::now() + ros::WallDuration(timeout_s);
    int newer = 0;
    std::uint32_t last = seq;
    while (ros::WallTime::now() < until) {
      mss::State::ConstPtr s = last_state();
      if (s && s->header.seq != last) {
        last = s->header.seq;
        if (++newer >= 2) return s;  // the second one: surely after the call
      }
      ros::WallDuration(0.005).sleep();
    }
    return nullptr;
  }

 private:
  void count(const std::string& topic, bool ok) {
    std::lock_guard<std::mutex> lock(mutex_);
    ++received_[topic];
    if (!ok) ++bad_[topic];
  }
  // Call with mutex_ held.
  void sequence(const std::string& topic, std::uint32_t seq) {
    auto it = last_seq_.find(topic);
    if (it != last_seq_.end()) {
      if (seq > it->second + 1) gaps_[topic + " missing"] += seq - it->second - 1;
      if (seq <= it->second) ++gaps_[topic + " out of order"];
    }
    last_seq_[topic] = seq;
  }

  void on_state(const mss::State::ConstPtr& s) {
    // critical_time_step is documented as +inf when no spring limits the step (every spring
    // cut): the one infinity the interface allows. It is counted, not failed.
    if (std::isinf(s->critical_time_step) && s->critical_time_step > 0) ++infinite_dt_cr_;
    const bool ok = all_finite(s->positions) && all_finite(s->velocities) &&
                    finite(s->kinetic_energy) && finite(s->potential_energy) &&
                    finite(s->elastic_energy) && finite(s->max_strain) && finite(s->sim_time) &&
                    finite(s->time_step) && !std::isnan(s->critical_time_step) &&
                    !(std::isinf(s->critical_time_step) && s->critical_time_step < 0) &&
                    finite(s->outer_step) && finite(s->real_time_factor);
    count("state", ok);
    std::lock_guard<std::mutex> lock(mutex_);
    sequence("state", s->header.seq);
    last_state_ = s;
    bodies_.insert(s->body_names.begin(), s->body_names.end());
    if (start_body_.empty() && loaded_bodies_.empty() && s->body_names.size() == 1)
      start_body_ = s->body_names[0];
  }
  void on_markers(const visualization_msgs::MarkerArray::ConstPtr& a) {
    count("markers", all_finite(a->markers));
  }
  void on_event(const mss::Event::ConstPtr& e) {
    bool values_ok = true;
    for (double v : e->values) values_ok = values_ok && std::isfinite(v);
    count("events", all_finite(e->targets) && values_ok && finite(e->sim_time));
    std::lock_guard<std::mutex> lock(mutex_);
    sequence("events", e->header.seq);
    if (e->what == "load_scene") {
      const auto has = [&](const char* file) { return e->detail.find(file) != std::string::npos; };
      loaded_bodies_.push_back(has("cloth.yaml") ? "cloth" : has("cube.yaml") ? "cube" : "");
    }
  }
  void on_tf(const tf2_msgs::TFMessage::ConstPtr& t) {
    bool ok = true;
    for (const auto& x : t->transforms)
      ok = ok && finite(x.transform.translation) && finite(x.transform.rotation);
    count("tf", ok);
  }
  void on_update(const visualization_msgs::InteractiveMarkerUpdate::ConstPtr& u) {
    count("interaction/update", all_finite(u->markers) && all_finite(u->poses));
  }
  void on_init(const visualization_msgs::InteractiveMarkerInit::ConstPtr& u) {
    count("interaction/update_full", all_finite(u->markers));
  }
  void on_log(const rosgraph_msgs::Log::ConstPtr& m) {
    if (m->name != kNode) return;
    const std::string::size_type at = m->msg.find(" rejected: ");
    if (at == std::string::npos) return;
    const std::string::size_type start = at + 11;
    const std::string::size_type colon = m->msg.find(':', start);
    const std::string key =
        m->msg.substr(0, at) + " rejected: " + m->msg.substr(start, colon == std::string::npos
                                                                        ? std::string::npos
                                                                        : colon - start);
    std::lock_guard<std::mutex> lock(mutex_);
    ++rejections_[key];
  }

  ros::CallbackQueue queue_;
  ros::NodeHandle nh_;
  ros::AsyncSpinner spinner_;
  std::vector<ros::Subscriber> subs_;
  mutable std::mutex mutex_;
  std::map<std::string, std::int64_t> received_, bad_, gaps_, rejections_;
  std::map<std::string, std::uint32_t> last_seq_;
  std::set<std::string> bodies_;
  std::set<std::string> reaction_bodies_;  // main thread only
  std::atomic<std::int64_t> infinite_dt_cr_{0};
  mss::State::ConstPtr last_state_;
  std::vector<std::string> loaded_bodies_;  // per load_scene event, the body of its scene
  std::string start_body_;                  // the body of the start scene
};

// --- what the generator knows about a request, and the verdict ---------------------------------

// A request built invalid names the field at fault and a text the refusal must contain (taken
// from the node's messages: src/core/world.cpp, src/ros/node.cpp, src/ros/file_access.cpp).
// Built valid: field empty.
struct Expect {
  std::string field;
  std::string pattern;
  bool valid() const { return field.empty(); }
};
Expect valid() { return {}; }
Expect fault(const std::string& field, const std::string& pattern) { return {field, pattern}; }

bool contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

// Refusals that depend on the state of the node, not on the request: they may answer a request
// built valid, or come before the field at fault of one built invalid (an earlier field that is
// only valid in the other scene, say). Per service, more are added.
bool state_refusal(const std::string& m, const std::vector<std::string>& extra) {
  for (const char* body : {"unknown body 'cloth'", "unknown body 'cube'", "unknown body 'rope'"})
    if (contains(m, body)) return true;
  if (contains(m, " was cut") || contains(m, " is cut")) return true;  // World; ~attach
  static const std::regex index(R"(^node index (-?[0-9]+) out of range for body '(cloth|cube)')");
  static const std::regex count(R"(^nodes: ([0-9]+) given, more than the [0-9]+ nodes of body)");
  std::smatch match;
  // Inside the cloth's 0..399 but outside the cube's 0..124 (and the list lengths likewise).
  if (std::regex_search(m, match, index) && std::stoll(match[1].str()) >= 0 &&
      std::stoll(match[1].str()) < kMaxNodes)
    return true;
  if (std::regex_search(m, match, count) && std::stoll(match[1].str()) <= kMaxNodes) return true;
  for (const std::string& e : extra)
    if (contains(m, e)) return true;
  return false;
}

std::string shorten(const std::string& s) {
  std::string out = s.size() > 240 ? s.substr(0, 240) + "...(" + std::to_string(s.size()) + ")" : s;
  for (char& c : out)
    if (static_cast<unsigned char>(c) < 32) c = '?';
  return out;
}

struct ServiceRun {
  std::string name;
  std::int64_t sent = 0;
  std::int64_t valid_succeeded = 0;   // built valid, success
  std::int64_t valid_state = 0;       // built valid, refused for a reason of state
  std::int64_t invalid_named = 0;     // built invalid, refused naming the field at fault
  std::int64_t invalid_state = 0;     // built invalid, refused first for a reason of state
  std::int64_t no_server_absent = 0;  // ~tuning/<body> of a body not in the scene: no server
  std::int64_t no_server_load = 0;    // ~tuning/<body> gone with a scene load during the call
  std::int64_t call_failed = 0;       // transport failure: the node died or threw
  std::int64_t defects = 0;           // anything else (examples below)
  std::map<std::string, std::int64_t> by_field;  // invalid_named per field
  std::vector<std::string> examples;  // the first few defects
  double seconds = 0.0;

  void defect(std::int64_t k, const std::string& what) {
    ++defects;
    if (examples.size() < 6) examples.push_back("#" + std::to_string(k) + ": " + what);
  }
  // The verdict on one answer (success, message) to a request built as `e`.
  void judge(std::int64_t k, const Expect& e, bool success, const std::string& message,
             const std::vector<std::string>& state_extra) {
    if (!success && message.empty()) {
      defect(k, "refused without a message");
    } else if (e.valid()) {
      if (success) {
        ++valid_succeeded;
      } else if (state_refusal(message, state_extra)) {
        ++valid_state;
      } else {
        defect(k, "built valid, refused: '" + shorten(message) + "'");
      }
    } else if (success) {
      defect(k, "invalid " + e.field + " accepted: '" + shorten(message) + "'");
    } else if (contains(message, e.pattern)) {
      ++invalid_named;
      ++by_field[e.field];
    } else if (state_refusal(message, state_extra)) {
      ++invalid_state;
    } else {
      defect(k, "invalid " + e.field + " (expected '" + shorten(e.pattern) + "'), refused: '" +
                    shorten(message) + "'");
    }
  }
};

// --- the requests -------------------------------------------------------------------------------

const std::vector<std::string> kBodies = {"cloth", "cube", "rope"};
const std::vector<std::string> kFrames = {"world", "cloth", "cube", "no_such_frame"};
const std::vector<std::string> kIntegrators = {"central_difference", "symplectic_euler",
                                               "velocity_verlet", "rk4", "implicit_euler",
                                               "projective_dynamics", "vbd", "bdf2"};

bool known(const std::vector<std::string>& names, const std::string& s) {
  return std::find(names.begin(), names.end(), s) != names.end();
}

bool valid_position(const geometry_msgs::Point& p) {
  for (double v : {p.x, p.y, p.z})
    if (!std::isfinite(v) || std::abs(v) > kMaxCoordinateM) return false;
  return true;
}

// World::check_nodes in its order: the list, its length, then each index (in any scene).
Expect nodes_fault(const std::vector<int>& nodes, const std::string& field = "nodes") {
  if (nodes.empty()) return fault(field, field + ": empty list");
  if (nodes.size() > static_cast<std::size_t>(kMaxNodes))
    return fault(field, field + ": " + std::to_string(nodes.size()) + " given, more than the");
  for (int n : nodes)
    if (n < 0 || n >= kMaxNodes)
      return fault(field, "node index " + std::to_string(n) + " out of range");
  return valid();
}

Expect body_fault(const std::string& body) {
  return known(kBodies, body) ? valid() : fault("body", "unknown body '" + body + "'");
}

std::string scene_path(Random& r) {
  static const std::string pkg = ros::package::getPath("mass_spring_sim");
  switch (r.below(16)) {
    case 0: return "package://mass_spring_sim/config/cloth.yaml";  // valid: rare, a rebuild
    case 1: return pkg + "/config/cube.yaml";                      // valid
    case 2: return "/etc/passwd";
    case 3: return pkg + "/config/../package.xml";
    case 4: return "/dev/zero";
    case 5: return "/dev/urandom";
    case 6: return "/proc/self/mem";
    case 7: return pkg + "/config";
    case 8: return pkg + "/config/" + std::string(5000, 'x') + ".yaml";
    case 9: return "package://";
    case 10: return "package://mass_spring_sim/../../../../etc/passwd";
    case 11: return "";
    case 12: return pkg + "/config/cloth.yaml" + std::string(1, '\0') + "/../../../etc/passwd";
    case 13: return "../../../../../../etc/shadow";
    default: return r.bytes(static_cast<std::size_t>(1 + r.below(64)));
  }
}

// The state files: ~state_dir is the node's default, the ROS home (the test runs in the same
// environment as the node).
std::string state_dir() {
  const char* ros_home = std::getenv("ROS_HOME");
  const char* home = std::getenv("HOME");
  return ros_home && *ros_home ? ros_home : home && *home ? std::string(home) + "/.ros" : "";
}
const std::vector<std::string> kSaved = {"fuzz_0.state", "fuzz_1.state", "fuzz_2.state"};
// Written by the test before the fuzz: damaged copies of a saved cloth state, garbage, too big.
const std::vector<std::string> kDamaged = {"fuzz_truncated.state", "fuzz_flipped.state",
                                           "fuzz_garbage.state"};
const std::string kTooBig = "fuzz_big.state";
const std::string kOutside = "../fuzz_outside.state";  // must never be written

// A path for ~save_state (write) or ~load_state (read). Every refusal of a bad path names it
// (a relative name as the node sees it: inside ~state_dir).
Expect state_file_path(Random& r, bool write, std::string* path) {
  const std::string dir = state_dir() + "/";
  const auto named = [](const std::string& seen, const std::string& rest) {
    return fault("path", "path: '" + seen + "'" + rest);
  };
  switch (r.below(write ? 14 : 18)) {
    case 0: *path = ""; return fault("path", "path: empty");
    case 1: *path = r.pick(kSaved) + std::string(1, '\0') + "/../x";
      return fault("path", "path: contains a NUL");
    case 2: *path = "/etc/passwd"; return named(*path, " resolves to");
    case 3: *path = kOutside; return named(dir + *path, " resolves to");
    case 4: *path = "/dev/null"; return named(*path, " resolves to");
    case 5: *path = ".";
      return named(dir + *path,
                   write ? ": exists and is not a regular file" : ": not a regular file");
    case 6: *path = "no_such_dir/x.state";
      return named(dir + *path, write ? ": no such directory" : ": no such file");
    case 7: *path = std::string(5000, 'x') + ".state"; return named(dir + *path, "");
    case 8: *path = "sub/../" + r.pick(kSaved); return valid();  // folds to a name inside
    case 9: *path = dir + r.pick(kSaved); return valid();
    case 10: case 11: case 12: case 13: *path = r.pick(kSaved); return valid();
    // ~load_state only:
    case 14: *path = r.pick(kDamaged); return fault("path", "state file '");
    case 15: *path = kTooBig; return named(dir + *path, ": ");
    case 16: *path = r.bytes(static_cast<std::size_t>(1 + r.below(64)));
      return fault("path", "path: ");  // no such file, or not inside, or a NUL
    default: *path = "fuzz_never_saved.state"; return named(dir + *path, ": no such file");
  }
}

// --- dynamic_reconfigure ------------------------------------------------------------------------

void set_double(dynamic_reconfigure::Config& c, const std::string& name, double v) {
  dynamic_reconfigure::DoubleParameter p;
  p.name = name;
  p.value = v;
  c.doubles.push_back(p);
}
bool get_double(const dynamic_reconfigure::Config& c, const std::string& name, double* v) {
  for (const auto& p : c.doubles)
    if (p.name == name) return *v = p.value, true;
  return false;
}
bool get_str(const dynamic_reconfigure::Config& c, const std::string& name, std::string* v) {
  for (const auto& p : c.strs)
    if (p.name == name) return *v = p.value, true;
  return false;
}
bool get_bool(const dynamic_reconfigure::Config& c, const std::string& name, bool* v) {
  for (const auto& p : c.bools)
    if (p.name == name) return *v = p.value, true;
  return false;
}

double bad_double(Random& r, const std::vector<double>& extra) {
  std::vector<double> v = {std::numeric_limits<double>::quiet_NaN(),
                           -std::numeric_limits<double>::quiet_NaN(),
                           std::numeric_limits<double>::infinity(),
                           -std::numeric_limits<double>::infinity(),
                           -std::numeric_limits<double>::max(), -1.0, -1e-300};
  v.insert(v.end(), extra.begin(), extra.end());
  return r.pick(v);
}

// A ~tuning request: some of its fields, each valid (a value never seen before: uniform) or bad.
// The fault is the first bad field in Tuning::on_global's order. `sent` keeps what was sent.
struct TuningRequest {
  dynamic_reconfigure::Config config;
  std::map<std::string, double> doubles;
  std::string integrator;
  bool has_paused = false, paused = false;
  Expect expect;
};

TuningRequest global_tuning(Random& r) {
  TuningRequest t;
  std::string first_bad;
  const bool env = r.chance(0.6), safety = r.chance(0.6), integ = r.chance(0.3);
  if (env || !(safety || integ)) {
    const bool ok = r.chance(0.7);
    t.doubles["environment_damping"] = ok ? r.uniform(0.0, 5.0) : bad_double(r, {});
    if (!ok) first_bad = "environment_damping";
  }
  if (safety) {
    const bool ok = r.chance(0.7);
    t.doubles["safety_factor"] =
        ok ? r.uniform(0.1, 1.0)
           : bad_double(r, {0.0, -0.0, 1.0000001, 1.5, 1e300, 1e-300, 9.9e-4,
                            std::numeric_limits<double>::denorm_min()});
    if (!ok && first_bad.empty()) first_bad = "safety_factor";
  }
  for (const auto& kv : t.doubles) set_double(t.config, kv.first, kv.second);
  if (integ) {
    t.integrator = r.chance(0.7) ? r.pick(kIntegrators) : r.name(kIntegrators);
    if (!known(kIntegrators, t.integrator) && first_bad.empty()) first_bad = "integrator";
    dynamic_reconfigure::StrParameter p;
    p.name = "integrator";
    p.value = t.integrator;
    t.config.strs.push_back(p);
  }
  if (r.chance(0.15)) {
    t.has_paused = true;
    t.paused = r.chance(0.5);
    dynamic_reconfigure::BoolParameter p;
    p.name = "paused";
    p.value = t.paused;
    t.config.bools.push_back(p);
  }
  if (!first_bad.empty()) t.expect = fault(first_bad, "~tuning rejected: " + first_bad);
  return t;
}

// A ~tuning/<body> request (World::check_spring_scale's order: both signs first, then the
// upper bound). `body` is where it goes: usually the body of the scene now (`current`), now and
// then the other scene's or a body that no scene has.
TuningRequest body_tuning(Random& r, const std::string& current, std::string* body) {
  TuningRequest t;
  const std::string other = current == "cloth" ? "cube" : "cloth";
  *body = r.chance(0.85) ? current : (r.chance(0.7) ? other : "rope");
  const bool stiff = r.chance(0.7), damp = !stiff || r.chance(0.5);
  bool stiff_sign = false, damp_sign = false, stiff_big = false, damp_big = false;
  if (stiff) {
    double v = r.uniform(0.5, 2.0);
    if (r.chance(0.3)) {
      v = bad_double(r, {0.0, -0.0, 2e6, 1e300, std::numeric_limits<double>::max()});
      stiff_sign = !std::isfinite(v) || v <= 0.0;
      stiff_big = !stiff_sign;
    }
    t.doubles["stiffness_scale"] = v;
  }
  if (damp) {
    double v = r.uniform(0.0, 2.0);
    if (r.chance(0.3)) {
      v = bad_double(r, {2e6, 1e300});
      damp_sign = !std::isfinite(v) || v < 0.0;
      damp_big = !damp_sign;
    }
    t.doubles["damping_scale"] = v;
  }
  for (const auto& kv : t.doubles) set_double(t.config, kv.first, kv.second);
  const std::string server = "~tuning/" + *body + " rejected: ";
  if (stiff_sign) t.expect = fault("stiffness_scale", server + "stiffness_scale");
  else if (damp_sign) t.expect = fault("damping_scale", server + "damping_scale");
  else if (stiff_big) t.expect = fault("stiffness_scale", server + "stiffness_scale");
  else if (damp_big) t.expect = fault("damping_scale", server + "damping_scale");
  return t;
}

// The values a ~tuning or ~tuning/<body> answer shows must be ones the node can be in.
bool shows_values_in_force(const dynamic_reconfigure::Config& c, bool body, std::string* why) {
  double a = 0.0, b = 0.0;
  if (body) {
    if (!get_double(c, "stiffness_scale", &a) || !get_double(c, "damping_scale", &b))
      return *why = "scales missing", false;
    if (!(a > 0.0 && a <= kMaxSpringScale && b >= 0.0 && b <= kMaxSpringScale))
      return *why = "scales (" + std::to_string(a) + ", " + std::to_string(b) + ") not valid",
             false;
    return true;
  }
  std::string integ;
  if (!get_double(c, "environment_damping", &a) || !get_double(c, "safety_factor", &b) ||
      !get_str(c, "integrator", &integ))
    return *why = "fields missing", false;
  if (!(std::isfinite(a) && a >= 0.0 && b > 0.0 && b <= 1.0 && known(kIntegrators, integ)))
    return *why = "values (" + std::to_string(a) + ", " + std::to_string(b) + ", '" +
                  shorten(integ) + "') not valid",
           false;
  return true;
}

// The answer to a ~tuning(/<body>) request: a valid one shows exactly what was sent; a rejected
// one is rejected whole (no field sent with a fresh valid value shows it). Returns a defect or "".
std::string judge_tuning(const TuningRequest& t, const dynamic_reconfigure::Config& answer,
                         bool body) {
  std::string why;
  if (!shows_values_in_force(answer, body, &why)) return why;
  for (const auto& kv : t.doubles) {
    double shown = 0.0;
    get_double(answer, kv.first, &shown);
    if (t.expect.valid() && shown != kv.second)
      return "valid " + kv.first + " " + std::to_string(kv.second) + " shown as " +
             std::to_string(shown);
    if (!t.expect.valid() && shown == kv.second)
      return "rejected request (" + t.expect.field + "), but " + kv.first + " " +
             std::to_string(kv.second) + " was applied";
  }
  if (t.expect.valid() && !t.integrator.empty()) {
    std::string shown;
    get_str(answer, "integrator", &shown);
    if (shown != t.integrator)
      return "valid integrator '" + t.integrator + "' shown as '" + shown + "'";
  }
  if (t.expect.valid() && t.has_paused) {
    bool shown = false;
    get_bool(answer, "paused", &shown);
    if (shown != t.paused) return "valid paused not shown";
  }
  return "";
}

// --- the generators, one per service ---------------------------------------------------------

// Calls service `name` of type Srv `n` times with requests from `make`; judges every answer.
// `before`, when given, runs before each request (a valid grab before a release: the success
// path needs one). `check`, when given, looks at a successful answer and returns a defect or "".
template <class Srv>
struct Fuzzer {
  std::string name;
  std::function<Expect(Random&, typename Srv::Request&)> make;
  std::vector<std::string> state_extra;  // this service's own refusals of state
  std::function<void(Random&)> before;
  std::function<std::string(const typename Srv::Request&, const typename Srv::Response&)> check;

  // n requests; only_invalid: skip the ones built valid (up to 50 n tries).
  ServiceRun run(int n, std::uint64_t seed, bool only_invalid = false) const {
    ServiceRun out;
    out.name = name;
    Random r(seed);
    ros::NodeHandle nh;
    ros::ServiceClient client = nh.serviceClient<Srv>(kNode + "/" + name, true);
    const auto t0 = std::chrono::steady_clock::now();
    for (std::int64_t k = 0, tries = 0; k < n && ros::ok() && tries < 50LL * n; ++tries) {
      if (!client.isValid()) client = nh.serviceClient<Srv>(kNode + "/" + name, true);
      if (before && !only_invalid) before(r);
      Srv srv;
      const Expect e = make(r, srv.request);
      if (only_invalid && e.valid()) continue;
      ++out.sent;
      ++k;
      if (!client.call(srv)) {
        ++out.call_failed;
        continue;
      }
      out.judge(k, e, srv.response.success, srv.response.message, state_extra);
      if (srv.response.success && check) {
        const std::string d = check(srv.request, srv.response);
        if (!d.empty()) out.defect(k, d);
      }
    }
    out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return out;
  }
};

// ~tuning or ~tuning/<body> (dynamic_reconfigure/Reconfigure: no message; a rejection is a
// warning on /rosout, counted by the Watch). ~tuning/<body> is judged against the scene in force
// (Watch::scene, from the load_scene events): the server of a body not in the scene must not
// answer, the server of the scene's body must, unless a scene load during the call changed
// that (a load removes the servers of the bodies the new scene lacks and adds its own; the
// server of a body both scenes have stays, so a reload of the same scene loses no call).
ServiceRun fuzz_tuning(bool body, int n, std::uint64_t seed, const Watch& watch,
                       bool only_invalid = false,
                       std::map<std::string, std::int64_t>* expected_rejections = nullptr) {
  ServiceRun out;
  out.name = body ? "tuning/<body>" : "tuning";
  Random r(seed);
  ros::NodeHandle nh;
  ros::ServiceClient global = nh.serviceClient<Reconfigure>(kNode + "/tuning/set_parameters", true);
  const auto t0 = std::chrono::steady_clock::now();
  for (std::int64_t k = 0, tries = 0; k < n && ros::ok() && tries < 50LL * n; ++tries) {
    std::string target;
    const Watch::SceneSeen scene = watch.scene();
    const std::string current = scene.body.empty() ? "cloth" : scene.body;
    const TuningRequest t = body ? body_tuning(r, current, &target) : global_tuning(r);
    if (only_invalid && (t.expect.valid() || (body && target != "cloth"))) continue;
    ++out.sent;
    ++k;
    Reconfigure srv;
    srv.request.config = t.config;
    bool called = false;
    if (body) {
      // Not persistent: the server goes with a load of the other scene, and comes back.
      ros::ServiceClient c =
          nh.serviceClient<Reconfigure>(kNode + "/tuning/" + target + "/set_parameters");
      const bool in_scene = !scene.body.empty() && target == scene.body;
      const bool answered = c.call(srv);
      // Answered with no body of that name in the scene, or no answer from the scene's body:
      // right only when a scene with (without) the body was loaded during the call.
      if (answered != in_scene && !watch.loaded_since(scene.loads, answered, target, 2.0)) {
        out.defect(k, "~tuning/" + target + (answered ? " answered" : " found no server") +
                          ", the scene's body is '" + scene.body + "' (and no load changed that)");
        continue;
      }
      if (!answered) {
        ++(in_scene ? out.no_server_load : out.no_server_absent);
        continue;
      }
      called = true;
    } else {
      if (!global.isValid())
        global = nh.serviceClient<Reconfigure>(kNode + "/tuning/set_parameters", true);
      called = global.call(srv);
    }
    if (!called) {
      ++out.call_failed;
      continue;
    }
    const std::string d = judge_tuning(t, srv.response.config, body);
    if (!d.empty()) {
      out.defect(k, d);
    } else if (t.expect.valid()) {
      ++out.valid_succeeded;
    } else {
      ++out.invalid_named;  // rejected whole; the warning naming the field is counted apart
      ++out.by_field[t.expect.field];
      if (expected_rejections) ++(*expected_rejections)[t.expect.pattern];
    }
  }
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

InteractiveMarkerFeedback random_feedback(Random& r) {
  static const std::vector<std::string> markers = {"cloth", "cube", "cloth/pin/0", "cloth/pin/19",
                                                   "cube/pin/0", "rope"};
  InteractiveMarkerFeedback f;
  f.header.frame_id = r.chance(0.8) ? "world" : r.name(kFrames);
  f.header.stamp = ros::Time::now();
  f.client_id = r.chance(0.9) ? "/fuzz" : r.bytes(8);
  f.marker_name = r.chance(0.9) ? r.pick(markers) : r.name(kBodies);
  f.control_name = r.chance(0.8) ? (r.chance(0.5) ? "drag" : "move_pin") : r.bytes(4);
  f.event_type = static_cast<std::uint8_t>(r.chance(0.9) ? r.below(6) : r.below(256));
  f.pose.position = r.point(1.5);
  f.pose.orientation = r.quaternion();
  f.menu_entry_id = static_cast<std::uint32_t>(r.chance(0.9) ? r.below(6) : r.below(1 << 30));
  f.mouse_point = r.point(1.5);
  f.mouse_point_valid = r.chance(0.8);
  return f;
}

template <class T>
std::string to_string(const std::map<std::string, T>& m) {
  std::ostringstream out;
  for (const auto& kv : m) out << " " << kv.first << "=" << kv.second;
  return out.str();
}

using mss::Attach;
using mss::Cut;
using mss::Detach;
using mss::Grab;
using mss::LoadScene;
using mss::LoadState;
using mss::NearestNode;
using mss::Pin;
using mss::Release;
using mss::SaveState;
using mss::SetIntegrator;
using mss::Step;
using std_srvs::SetBool;
using std_srvs::Trigger;

// The generators (shared by the concurrent fuzz and the paused check).
struct Generators {
  Fuzzer<Pin> pin{"pin", [](Random& r, Pin::Request& q) {
    q.body = r.name(kBodies);
    q.nodes = r.indices();
    q.pinned = r.chance(0.6);
    const std::size_t n = r.chance(0.7) ? 0 : (r.chance(0.7) ? q.nodes.size() : r.below(5));
    for (std::size_t k = 0; k < n; ++k) q.positions.push_back(r.point(1.5));
    // World::pin: body, nodes, then the positions.
    if (Expect e = body_fault(q.body); !e.valid()) return e;
    if (Expect e = nodes_fault(q.nodes); !e.valid()) return e;
    if (q.positions.empty()) return valid();
    if (!q.pinned) return fault("positions", "positions: only allowed when pinning");
    if (q.positions.size() != q.nodes.size())
      return fault("positions", "positions: " + std::to_string(q.positions.size()) + " given for");
    for (std::size_t k = 0; k < q.positions.size(); ++k)
      if (!valid_position(q.positions[k]))
        return fault("positions",
                     "positions[" + std::to_string(k) + "]: must be finite and within");
    return valid();
  }, {}, {}, {}};

  Fuzzer<Grab> grab{"grab", [](Random& r, Grab::Request& q) {
    q.body = r.name(kBodies);
    q.node = r.chance(0.3) ? r.below(8) : r.index();  // ~release asks for nodes 0..7
    q.target = r.point(1.5);
    if (Expect e = body_fault(q.body); !e.valid()) return e;
    if (Expect e = nodes_fault({q.node}, "node"); !e.valid()) return e;
    if (!valid_position(q.target)) return fault("target", "target: must be finite and within");
    return valid();
  }, {}, {}, {}};

  Fuzzer<Release> release{"release", [](Random& r, Release::Request& q) {
    q.body = r.name(kBodies);
    q.node = r.chance(0.5) ? r.below(8) : r.index();
    if (Expect e = body_fault(q.body); !e.valid()) return e;
    return nodes_fault({q.node}, "node");
  }, {" is not grabbed"}, {}, {}};

  Fuzzer<Cut> cut{"cut",
                  [](Random& r, Cut::Request& q) {
                    q.body = r.name(kBodies);
                    q.nodes = r.indices();
                    if (q.nodes.size() > 3 && r.chance(0.9)) q.nodes.resize(3);  // keep some cloth
                    if (Expect e = body_fault(q.body); !e.valid()) return e;
                    return nodes_fault(q.nodes);
                  },
                  {},
                  {},
                  [](const Cut::Request&, const Cut::Response& res) {
                    return res.springs_removed >= 0
                               ? std::string()
                               : "springs_removed " + std::to_string(res.springs_removed);
                  }};

  // An answer names a live node of a body of the scenes, at a finite distance (the paused check
  // compares it with ~state exactly).
  Fuzzer<NearestNode> nearest{"nearest_node", [](Random& r, NearestNode::Request& q) {
    q.point = r.point(1.5);
    return valid_position(q.point) ? valid() : fault("point", "point: must be finite and within");
  }, {"no live node"}, {}, [](const NearestNode::Request&, const NearestNode::Response& res) {
    const int count = res.body == "cloth" ? 400 : res.body == "cube" ? 125 : 0;
    if (count == 0) return "body '" + shorten(res.body) + "'";
    if (res.node < 0 || res.node >= count)
      return "node " + std::to_string(res.node) + " of '" + res.body + "'";
    if (!std::isfinite(res.distance) || res.distance < 0.0)
      return "distance " + std::to_string(res.distance);
    return std::string();
  }};

  Fuzzer<Step> step{"step", [](Random& r, Step::Request& q) {
    switch (r.below(8)) {
      case 0: q.steps = 0; break;
      case 1: q.steps = -1; break;
      case 2: q.steps = INT_MIN; break;
      case 3: q.steps = INT_MAX; break;
      case 4: q.steps = 100001; break;
      default: q.steps = 1 + r.below(5); return valid();
    }
    return fault("steps", "steps: must be in [1, 100000], got " + std::to_string(q.steps));
  }, {"~step works while paused", "unstable at step"}, {},
     [](const Step::Request& q, const Step::Response& res) {
    if (res.steps_taken != q.steps) return "steps_taken " + std::to_string(res.steps_taken);
    return std::isfinite(res.sim_time) ? std::string() : std::string("sim_time not finite");
  }};

  Fuzzer<LoadScene> load_scene{"load_scene", [](Random& r, LoadScene::Request& q) {
    q.path = scene_path(r);
    // A valid load rebuilds the scene and re-advertises topics: 1 in ~40 requests.
    if ((contains(q.path, "cloth.yaml") || contains(q.path, "cube.yaml")) &&
        !contains(q.path, std::string(1, '\0')) && r.chance(0.7))
      q.path = "/etc/passwd";
    const bool ok = (contains(q.path, "cloth.yaml") || contains(q.path, "cube.yaml")) &&
                    !contains(q.path, std::string(1, '\0'));
    return ok ? valid() : fault("path", "path: ");
  }, {}, {}, {}};

  Fuzzer<Trigger> reset{"reset", [](Random&, Trigger::Request&) { return valid(); }, {}, {}, {}};
  Fuzzer<SetBool> pause{"pause", [](Random& r, SetBool::Request& q) {
    q.data = r.chance(0.5);
    return valid();
  }, {}, {}, {}};

  Fuzzer<SetIntegrator> set_integrator{"set_integrator", [](Random& r, SetIntegrator::Request& q) {
    q.integrator = r.chance(0.6) ? r.pick(kIntegrators) : r.name(kIntegrators);
    return known(kIntegrators, q.integrator)
               ? valid()
               : fault("integrator", "integrator: unknown integrator '" + q.integrator + "'");
  }, {}, {}, {}};

  // on_attach's order: nodes empty, detach_force, frame_id empty, the frame, then per node: the
  // body and index, cut or grabbed (state), given twice (only the smallest repeated value is
  // looked for: any repetition is found, at that value).
  Fuzzer<Attach> attach{"attach", [](Random& r, Attach::Request& q) {
    q.body = r.name(kBodies);
    q.nodes = r.indices();
    q.frame_id = r.name(kFrames);
    q.detach_force = r.chance(0.5) ? r.uniform(0.0, 10.0) : r.value(10.0);
    if (q.nodes.empty()) return fault("nodes", "nodes: empty");
    if (!std::isfinite(q.detach_force) || q.detach_force < 0.0)
      return fault("detach_force", "detach_force: must be >= 0");
    if (q.frame_id.empty()) return fault("frame_id", "frame_id: empty");
    if (!known(kFrames, q.frame_id) || q.frame_id == "no_such_frame")
      return fault("frame_id", "frame '" + q.frame_id + "'");
    if (!known(kBodies, q.body)) return fault("body", "unknown body '" + q.body + "'");
    std::vector<int> sorted(q.nodes.begin(), q.nodes.end());
    std::sort(sorted.begin(), sorted.end());
    const auto twice = std::adjacent_find(sorted.begin(), sorted.end());
    for (int n : q.nodes) {
      if (n < 0 || n >= kMaxNodes)
        return fault("nodes", "node index " + std::to_string(n) + " out of range");
      if (twice != sorted.end() && n == *twice)
        return fault("nodes", "node " + std::to_string(n) + " given twice");
    }
    return valid();
  }, {"already grabbed", "frame 'cloth' not available", "frame 'cube' not available"}, {}, {}};

  // After the fix in on_detach: the body and every index are checked like ~release's.
  Fuzzer<Detach> detach{"detach", [](Random& r, Detach::Request& q) {
    q.body = r.name(kBodies);
    if (r.chance(0.7)) q.nodes = r.indices();
    if (Expect e = body_fault(q.body); !e.valid()) return e;
    for (int n : q.nodes)
      if (n < 0 || n >= kMaxNodes)
        return fault("nodes", "node index " + std::to_string(n) + " out of range");
    return valid();
  }, {"no attached node of '"}, {}, {}};

  Fuzzer<SaveState> save_state{"save_state", [](Random& r, SaveState::Request& q) {
    return state_file_path(r, true, &q.path);
  }, {}, {}, {}};

  Fuzzer<LoadState> load_state{"load_state", [](Random& r, LoadState::Request& q) {
    return state_file_path(r, false, &q.path);
  }, {": no such file", "saved for another scene", "(this scene's state file size)"}, {}, {}};
};

// Writes the damaged and oversized state files from a real one; false if that fails.
bool write_state_files(const std::string& dir, const std::string& good) {
  std::ifstream in(dir + "/" + good, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (bytes.size() < 200) return false;
  std::string flipped = bytes;
  flipped[bytes.size() / 2] = static_cast<char>(flipped[bytes.size() / 2] ^ 0x10);
  Random r(7);
  const std::vector<std::pair<std::string, std::string>> files = {
      {kDamaged[0], bytes.substr(0, bytes.size() / 2)},
      {kDamaged[1], flipped},
      {kDamaged[2], r.bytes(bytes.size())},
      {kTooBig, std::string(16 * bytes.size() + (1 << 20), '\0')}};
  for (const auto& f : files) {
    std::ofstream out(dir + "/" + f.first, std::ios::binary | std::ios::trunc);
    out << f.second;
    if (!out) return false;
  }
  return true;
}

void print(const ServiceRun& k) {
  std::printf("[fuzz] %-15s sent %6lld  valid: success %6lld state %5lld  invalid: named %6lld "
              "state %4lld  no server: body absent %lld, scene load %lld  call failed %lld  "
              "defects %lld  %.1f s (%.0f/s)\n",
              k.name.c_str(), static_cast<long long>(k.sent),
              static_cast<long long>(k.valid_succeeded), static_cast<long long>(k.valid_state),
              static_cast<long long>(k.invalid_named), static_cast<long long>(k.invalid_state),
              static_cast<long long>(k.no_server_absent),
              static_cast<long long>(k.no_server_load), static_cast<long long>(k.call_failed),
              static_cast<long long>(k.defects), k.seconds, k.sent / std::max(k.seconds, 1e-9));
  if (!k.by_field.empty())
    std::printf("[fuzz]   refused, by field:%s\n", to_string(k.by_field).c_str());
}

void expect_clean(const ServiceRun& k) {
  EXPECT_EQ(k.call_failed, 0) << k.name << ": calls failed (node died or threw)";
  EXPECT_EQ(k.defects, 0) << k.name << ": " << [&] {
    std::string s;
    for (const std::string& e : k.examples) s += "\n  " + e;
    return s;
  }();
}

bool same_world(const mss::State& a, const mss::State& b, std::string* why) {
  if (a.state_hash != b.state_hash) return *why = "state_hash changed", false;
  if (a.step != b.step) return *why = "step changed", false;
  if (a.positions != b.positions) return *why = "positions changed", false;
  if (a.pinned != b.pinned || a.grabbed != b.grabbed || a.alive != b.alive)
    return *why = "pinned/grabbed/alive changed", false;
  if (a.body_names != b.body_names) return *why = "bodies changed", false;
  return true;
}

TEST(FuzzNode, RandomRequestsAndFeedbackNeverCrashOrPublishNonFinite) {
  ros::NodeHandle nh;
  ros::NodeHandle pnh("~");
  int per_service = 10000, per_new = 2000, sequential = 200, feedback = 100000, seed = 1;
  double feedback_rate_hz = 5000.0;
  pnh.param("requests_per_service", per_service, per_service);
  pnh.param("requests_new", per_new, per_new);
  pnh.param("sequential", sequential, sequential);
  pnh.param("feedback", feedback, feedback);
  pnh.param("feedback_rate", feedback_rate_hz, feedback_rate_hz);
  pnh.param("seed", seed, seed);

  ASSERT_TRUE(ros::service::waitForService(kNode + "/load_state", ros::Duration(30.0)));
  ASSERT_TRUE(ros::service::waitForService(kNode + "/tuning/set_parameters", ros::Duration(30.0)));
  Watch watch;
  ros::Publisher fb_pub =
      nh.advertise<InteractiveMarkerFeedback>(kNode + "/interaction/feedback", 1000);
  // Wait until the node sees our feedback publisher and we see its state.
  const ros::WallTime wait_until = ros::WallTime::now() + ros::WallDuration(20.0);
  while ((fb_pub.getNumSubscribers() == 0 || !watch.last_state()) &&
         ros::WallTime::now() < wait_until)
    ros::WallDuration(0.05).sleep();
  ASSERT_GT(fb_pub.getNumSubscribers(), 0u) << "the node does not subscribe ~interaction/feedback";
  ASSERT_TRUE(watch.last_state()) << "no ~state";

  // A real state file of the cloth, and damaged copies of it, for ~load_state.
  const std::string dir = state_dir();
  ASSERT_FALSE(dir.empty()) << "neither ROS_HOME nor HOME is set";
  {
    SaveState save;
    save.request.path = kSaved[0];
    ASSERT_TRUE(ros::service::call(kNode + "/save_state", save));
    ASSERT_TRUE(save.response.success) << save.response.message;
    ASSERT_TRUE(write_state_files(dir, kSaved[0]));
  }
  std::filesystem::remove(dir + "/" + kOutside);

  const Generators g;
  const std::uint64_t s = static_cast<std::uint64_t>(seed) * 1000;
  // Now and then a valid grab (attach) of one of nodes 0..7 of the cloth right before a
  // ~release (~detach), so that their success path is fuzzed too (between the two calls other
  // threads may reset or reload; then the release is refused, which is fine).
  Fuzzer<Release> release = g.release;
  release.before = [&nh](Random& r) {
    if (!r.chance(0.2)) return;
    static thread_local ros::ServiceClient c = nh.serviceClient<Grab>(kNode + "/grab", true);
    Grab gr;
    gr.request.body = "cloth";
    gr.request.node = r.below(8);
    gr.request.target.z = 1.0;
    c.call(gr);
  };
  Fuzzer<Detach> detach = g.detach;
  detach.before = [&nh](Random& r) {
    if (!r.chance(0.2)) return;
    static thread_local ros::ServiceClient c = nh.serviceClient<Attach>(kNode + "/attach", true);
    Attach a;
    a.request.body = "cloth";
    a.request.nodes = {r.below(8)};
    a.request.frame_id = "world";
    c.call(a);
  };
  const int n = per_service;
  std::vector<std::function<ServiceRun()>> jobs = {
      [&] { return g.pin.run(n, s + 1); },
      [&] { return g.grab.run(n, s + 2); },
      [&] { return release.run(n, s + 3); },
      [&] { return g.cut.run(n, s + 4); },
      [&] { return g.nearest.run(n, s + 5); },
      [&] { return g.step.run(n, s + 6); },
      [&] { return g.load_scene.run(n, s + 7); },
      [&] { return g.reset.run(n, s + 8); },
      [&] { return g.pause.run(n, s + 9); },
      [&] { return g.set_integrator.run(n, s + 10); },
      [&] { return g.attach.run(n, s + 11); },
      [&] { return detach.run(n, s + 12); },
      [&] { return g.save_state.run(per_new, s + 14); },
      [&] { return g.load_state.run(per_new, s + 15); },
      [&] { return fuzz_tuning(false, per_new, s + 16, watch); },
      [&] { return fuzz_tuning(true, per_new, s + 17, watch); },
  };
  const std::size_t kOriginal = 12;  // the first 12 jobs: per_service each

  std::vector<ServiceRun> runs(jobs.size());
  std::vector<std::thread> threads;
  for (std::size_t k = 0; k < jobs.size(); ++k)
    threads.emplace_back([&runs, &jobs, k] { runs[k] = jobs[k](); });

  // Feedback from this thread, in bursts of 10 every 10/rate seconds.
  Random r(s + 13);
  std::int64_t feedback_sent = 0;
  const auto t0 = std::chrono::steady_clock::now();
  const ros::WallDuration burst_period(10.0 / feedback_rate_hz);
  ros::WallTime next = ros::WallTime::now();
  while (feedback_sent < feedback && ros::ok()) {
    for (int k = 0; k < 10 && feedback_sent < feedback; ++k, ++feedback_sent)
      fb_pub.publish(random_feedback(r));
    next += burst_period;
    const ros::WallTime now = ros::WallTime::now();
    if (next > now) (next - now).sleep();
    if (feedback_sent % 5000 == 0) watch.follow_reactions();
  }
  const double feedback_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  for (std::thread& t : threads) t.join();
  const double total_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  watch.follow_reactions();

  // --- paused: invalid requests change nothing; ~nearest_node answers the nearest node -------
  ros::ServiceClient load = nh.serviceClient<LoadScene>(kNode + "/load_scene");
  ros::ServiceClient pause = nh.serviceClient<SetBool>(kNode + "/pause");
  LoadScene ls;
  ls.request.path = "package://mass_spring_sim/config/cloth.yaml";
  ASSERT_TRUE(load.call(ls)) << "the node does not answer any more";
  EXPECT_TRUE(ls.response.success) << ls.response.message;
  SetBool hold;
  hold.request.data = true;
  ASSERT_TRUE(pause.call(hold));
  ros::WallDuration(0.3).sleep();  // the events of the load and the pause arrive
  const mss::State::ConstPtr before = watch.fresh_state();
  ASSERT_TRUE(before && before->paused && before->body_names == std::vector<std::string>{"cloth"});
  Reconfigure get_global, get_cloth;
  ASSERT_TRUE(ros::service::call(kNode + "/tuning/set_parameters", get_global));
  ASSERT_TRUE(ros::service::call(kNode + "/tuning/cloth/set_parameters", get_cloth));
  const std::int64_t events_before = watch.received("events");
  const auto rejections_before = watch.rejections();

  std::map<std::string, std::int64_t> expected_rejections;
  const int m = sequential;
  const std::uint64_t q = s + 100;
  std::vector<ServiceRun> paused_runs = {
      g.pin.run(m, q + 1, true),        g.grab.run(m, q + 2, true),
      g.release.run(m, q + 3, true),    g.cut.run(m, q + 4, true),
      g.nearest.run(m, q + 5, true),    g.step.run(m, q + 6, true),
      g.load_scene.run(m, q + 7, true), g.set_integrator.run(m, q + 10, true),
      g.attach.run(m, q + 11, true),    g.detach.run(m, q + 12, true),
      g.save_state.run(m, q + 14, true), g.load_state.run(m, q + 15, true),
      fuzz_tuning(false, m, q + 16, watch, true, &expected_rejections),
      fuzz_tuning(true, m, q + 17, watch, true, &expected_rejections)};
  // The fix in on_detach: an unknown body or index is an error naming it, not "nothing matches".
  {
    Detach d;
    d.request.body = "no_such_body";
    ASSERT_TRUE(ros::service::call(kNode + "/detach", d));
    EXPECT_FALSE(d.response.success);
    EXPECT_EQ(d.response.message, "unknown body 'no_such_body'");
    d.request.body = "cloth";
    d.request.nodes = {3, -1};
    ASSERT_TRUE(ros::service::call(kNode + "/detach", d));
    EXPECT_FALSE(d.response.success);
    EXPECT_EQ(d.response.message, "node index -1 out of range for body 'cloth' (0..399)");
    d.request.nodes = {3};  // valid, nothing attached: refused for that reason
    ASSERT_TRUE(ros::service::call(kNode + "/detach", d));
    EXPECT_FALSE(d.response.success);
    EXPECT_EQ(d.response.message, "no attached node of 'cloth' matches");
  }
  ros::WallDuration(0.3).sleep();
  const mss::State::ConstPtr after = watch.fresh_state();
  ASSERT_TRUE(after);
  std::string why;
  EXPECT_TRUE(same_world(*before, *after, &why)) << "invalid requests changed the world: " << why;
  EXPECT_EQ(watch.received("events"), events_before) << "invalid requests published events";
  EXPECT_FALSE(std::filesystem::exists(dir + "/" + kOutside))
      << "~save_state wrote outside ~state_dir";
  Reconfigure get_global2, get_cloth2;
  ASSERT_TRUE(ros::service::call(kNode + "/tuning/set_parameters", get_global2));
  ASSERT_TRUE(ros::service::call(kNode + "/tuning/cloth/set_parameters", get_cloth2));
  EXPECT_EQ(get_global2.response.config, get_global.response.config) << "~tuning changed";
  EXPECT_EQ(get_cloth2.response.config, get_cloth.response.config) << "~tuning/cloth changed";
  // Every rejected tuning request was reported on /rosout, naming its field.
  std::map<std::string, std::int64_t> logged;
  const ros::WallTime log_until = ros::WallTime::now() + ros::WallDuration(5.0);
  do {
    logged.clear();
    const auto now = watch.rejections();
    for (const auto& kv : now) {
      const auto b = rejections_before.find(kv.first);
      const std::int64_t d = kv.second - (b == rejections_before.end() ? 0 : b->second);
      if (d) logged[kv.first] = d;
    }
    if (logged == expected_rejections) break;
    ros::WallDuration(0.05).sleep();
  } while (ros::WallTime::now() < log_until);
  EXPECT_EQ(to_string(logged), to_string(expected_rejections)) << "tuning rejections on /rosout";

  // ~nearest_node against the paused ~state: the live node at the least distance, exactly.
  int nearest_checked = 0;
  {
    ros::ServiceClient c = nh.serviceClient<NearestNode>(kNode + "/nearest_node", true);
    Random rn(q + 50);
    for (int k = 0; k < 200; ++k) {
      NearestNode nn;
      nn.request.point.x = rn.uniform(-1.5, 1.5);
      nn.request.point.y = rn.uniform(-1.5, 1.5);
      nn.request.point.z = rn.uniform(-1.5, 1.5);
      ASSERT_TRUE(c.call(nn));
      ASSERT_TRUE(nn.response.success) << nn.response.message;
      ASSERT_EQ(nn.response.body, "cloth");
      ASSERT_GE(nn.response.node, 0);
      ASSERT_LT(nn.response.node, 400);
      const auto& p = nn.request.point;
      auto dist = [&p](const geometry_msgs::Point& x) {
        return std::sqrt((x.x - p.x) * (x.x - p.x) + (x.y - p.y) * (x.y - p.y) +
                         (x.z - p.z) * (x.z - p.z));
      };
      double best = std::numeric_limits<double>::infinity();
      for (std::size_t i = 0; i < after->positions.size(); ++i)
        if (after->alive[i]) best = std::min(best, dist(after->positions[i]));
      const double d = dist(after->positions[static_cast<std::size_t>(nn.response.node)]);
      EXPECT_TRUE(after->alive[static_cast<std::size_t>(nn.response.node)]);
      EXPECT_NEAR(nn.response.distance, d, 1e-9) << "point " << k;
      EXPECT_NEAR(nn.response.distance, best, 1e-9) << "point " << k << ": not the nearest";
      ++nearest_checked;
    }
  }

  // --- afterwards: still alive, and valid requests work and show in ~state ---------------------
  ros::ServiceClient pin = nh.serviceClient<Pin>(kNode + "/pin");
  SetBool run;
  run.request.data = false;
  ASSERT_TRUE(pause.call(run));
  Pin p;
  p.request.body = "cloth";
  p.request.nodes = {210};
  p.request.pinned = true;
  ASSERT_TRUE(pin.call(p));
  EXPECT_TRUE(p.response.success) << p.response.message;
  const ros::WallTime until = ros::WallTime::now() + ros::WallDuration(10.0);
  bool seen = false;
  while (!seen && ros::WallTime::now() < until) {
    mss::State::ConstPtr st = watch.last_state();
    seen = st && st->body_names == std::vector<std::string>{"cloth"} && st->pinned.size() == 400 &&
           st->pinned[210] && !st->paused;
    ros::WallDuration(0.02).sleep();
  }
  EXPECT_TRUE(seen) << "the pin of the final valid request does not show on ~state";
  ros::WallDuration(0.5).sleep();  // the last messages in flight reach the watch

  // Report (the figures in docs/reliability.md come from these lines).
  std::int64_t sent = 0;
  for (std::size_t k = 0; k < runs.size(); ++k) {
    const ServiceRun& run_k = runs[k];
    sent += run_k.sent;
    print(run_k);
    EXPECT_EQ(run_k.sent, k < kOriginal ? per_service : per_new) << run_k.name;
    expect_clean(run_k);
    // ~reset and ~pause have no input that can be wrong (Trigger; SetBool's bool).
    if (run_k.name != "reset" && run_k.name != "pause") {
      EXPECT_GT(run_k.invalid_named, 0) << run_k.name << ": no invalid request was refused";
    }
    EXPECT_GT(run_k.valid_succeeded, 0) << run_k.name << ": no valid request succeeded";
  }
  std::printf("[fuzz] requests %lld in %.1f s (%.0f/s); feedback %lld in %.1f s (%.0f/s)\n",
              static_cast<long long>(sent), total_s, sent / total_s,
              static_cast<long long>(feedback_sent), feedback_s, feedback_sent / feedback_s);
  std::printf("[fuzz] paused, invalid only (world, events, tuning unchanged afterwards):\n");
  for (const ServiceRun& run_k : paused_runs) {
    print(run_k);
    EXPECT_EQ(run_k.sent, sequential) << run_k.name;
    expect_clean(run_k);
    EXPECT_EQ(run_k.valid_succeeded + run_k.valid_state, 0) << run_k.name;
    EXPECT_GT(run_k.invalid_named, 0) << run_k.name;
  }
  std::printf("[fuzz] tuning rejections logged:%s\n", to_string(logged).c_str());
  std::printf("[fuzz] nearest_node checked against ~state: %d\n", nearest_checked);
  std::printf(
      "[fuzz] received:%s\n[fuzz] non-finite:%s (critical_time_step = +inf, allowed: %lld)\n"
      "[fuzz] seq gaps:%s\n",
      to_string(watch.received()).c_str(), to_string(watch.bad()).c_str(),
      static_cast<long long>(watch.infinite_critical_steps()), to_string(watch.gaps()).c_str());
  EXPECT_EQ(feedback_sent, feedback);
  EXPECT_TRUE(watch.bad().empty()) << "non-finite values published:" << to_string(watch.bad());
  EXPECT_TRUE(watch.gaps().empty()) << "messages lost or out of order:" << to_string(watch.gaps());
  for (const char* topic : {"state", "markers", "events", "tf", "interaction/update",
                            "interaction/update_full", "reaction"})
    EXPECT_GT(watch.received(topic), 0) << "nothing received on " << topic;

  for (const std::string& f : kSaved) std::filesystem::remove(dir + "/" + f);
  for (const std::string& f : kDamaged) std::filesystem::remove(dir + "/" + f);
  std::filesystem::remove(dir + "/" + kTooBig);
}

}  // namespace

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_fuzz_node");
  ros::NodeHandle nh;  // keeps the node up between the test's own handles
  const int rc = RUN_ALL_TESTS();
  ros::shutdown();
  return rc;
}
