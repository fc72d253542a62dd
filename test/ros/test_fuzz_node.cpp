// Fuzz test of mass_spring_node (rostest fuzz_node.test): random and malformed requests to every
// service and random interactive-marker feedback, all at once, while everything the node
// publishes is watched for NaN and Inf. Then the node must still be alive and a valid request
// must work.
//
// C++ rather than rospy so that ~10^5 service calls fit in about a minute: each service has its
// own thread with a persistent connection, and feedback is published from another thread at a
// fixed rate (below what the node's loop drains per iteration, so the server's queue of 100 does
// not drop much). Counts come from private parameters (fuzz_node.test):
//   ~requests_per_service (10000), ~feedback (100000), ~feedback_rate [Hz] (5000), ~seed (1)
// Every value is drawn from a seeded generator: a failing run repeats with the same ~seed (up to
// thread interleaving).
#include <geometry_msgs/WrenchStamped.h>
#include <gtest/gtest.h>
#include <ros/callback_queue.h>
#include <ros/package.h>
#include <ros/ros.h>
#include <std_srvs/SetBool.h>
#include <std_srvs/Trigger.h>
#include <tf2_msgs/TFMessage.h>
#include <visualization_msgs/InteractiveMarkerFeedback.h>
#include <visualization_msgs/InteractiveMarkerInit.h>
#include <visualization_msgs/InteractiveMarkerUpdate.h>
#include <visualization_msgs/MarkerArray.h>

#include <atomic>
#include <chrono>
#include <climits>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <mutex>
#include <random>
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
#include "mass_spring_sim/NearestNode.h"
#include "mass_spring_sim/Pin.h"
#include "mass_spring_sim/Release.h"
#include "mass_spring_sim/SetIntegrator.h"
#include "mass_spring_sim/State.h"
#include "mass_spring_sim/Step.h"

namespace mss = mass_spring_sim;
using visualization_msgs::InteractiveMarkerFeedback;

namespace {

const std::string kNode = "/mass_spring_node";

// --- random values, biased towards the edges --------------------------------------------------

class Random {
 public:
  explicit Random(std::uint64_t seed) : gen_(seed) {}

  int below(int n) { return std::uniform_int_distribution<int>(0, n - 1)(gen_); }
  bool chance(double p) { return std::uniform_real_distribution<double>(0.0, 1.0)(gen_) < p; }
  double uniform(double a, double b) { return std::uniform_real_distribution<double>(a, b)(gen_); }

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
      case 3: return known[static_cast<std::size_t>(below(static_cast<int>(known.size())))] + "\n";
      case 4: return std::string("cloth\0cube", 10);
      case 5: return "/";
      default: return known[static_cast<std::size_t>(below(static_cast<int>(known.size())))];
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

  std::mt19937_64& gen() { return gen_; }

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
// subscribers and counters go away: no callback can run on a destroyed Watch.
class Watch {
 public:
  Watch() : spinner_(2, &queue_) {
    nh_.setCallbackQueue(&queue_);
    subs_.push_back(nh_.subscribe(kNode + "/state", 100, &Watch::on_state, this));
    subs_.push_back(nh_.subscribe(kNode + "/markers", 10, &Watch::on_markers, this));
    subs_.push_back(nh_.subscribe(kNode + "/events", 1000, &Watch::on_event, this));
    subs_.push_back(nh_.subscribe("/tf", 100, &Watch::on_tf, this));
    subs_.push_back(nh_.subscribe(kNode + "/interaction/update", 100, &Watch::on_update, this));
    subs_.push_back(nh_.subscribe(kNode + "/interaction/update_full", 10, &Watch::on_init, this));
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
              kNode + "/reaction/" + b + "/" + kind, 100,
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
  std::map<std::string, std::int64_t> bad() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return bad_;
  }
  std::int64_t infinite_critical_steps() const { return infinite_dt_cr_; }
  mss::State::ConstPtr last_state() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return last_state_;
  }

 private:
  void count(const std::string& topic, bool ok) {
    std::lock_guard<std::mutex> lock(mutex_);
    ++received_[topic];
    if (!ok) ++bad_[topic];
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
    last_state_ = s;
    bodies_.insert(s->body_names.begin(), s->body_names.end());
  }
  void on_markers(const visualization_msgs::MarkerArray::ConstPtr& a) {
    count("markers", all_finite(a->markers));
  }
  void on_event(const mss::Event::ConstPtr& e) {
    count("events", all_finite(e->targets) && finite(e->sim_time));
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

  ros::CallbackQueue queue_;
  ros::NodeHandle nh_;
  ros::AsyncSpinner spinner_;
  std::vector<ros::Subscriber> subs_;
  mutable std::mutex mutex_;
  std::map<std::string, std::int64_t> received_, bad_;
  std::set<std::string> bodies_;
  std::set<std::string> reaction_bodies_;  // main thread only
  std::atomic<std::int64_t> infinite_dt_cr_{0};
  mss::State::ConstPtr last_state_;
};

// --- the requests -------------------------------------------------------------------------------

const std::vector<std::string> kBodies = {"cloth", "cube", "rope"};
const std::vector<std::string> kFrames = {"world", "cloth", "cube", "no_such_frame"};
const std::vector<std::string> kIntegrators = {"central_difference", "symplectic_euler",
                                               "velocity_verlet", "rk4", "implicit_euler",
                                               "projective_dynamics"};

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

struct ServiceRun {
  std::string name;
  std::int64_t sent = 0;
  std::int64_t succeeded = 0;     // success: true
  std::int64_t refused = 0;       // success: false, with a message
  std::int64_t no_message = 0;    // success: false and an empty message (a defect)
  std::int64_t call_failed = 0;   // transport failure: the node died or threw
  double seconds = 0.0;
};

// Calls service `name` of type Srv `n` times with requests from `make`. `before`, when given,
// runs before each request (a valid grab before a release: the success path needs one).
template <class Srv>
ServiceRun fuzz_service(const std::string& name, int n, std::uint64_t seed,
                        const std::function<void(Random&, typename Srv::Request&)>& make,
                        const std::function<void(Random&)>& before = {}) {
  ServiceRun run;
  run.name = name;
  Random r(seed);
  ros::NodeHandle nh;
  ros::ServiceClient client = nh.serviceClient<Srv>(kNode + "/" + name, true);
  const auto t0 = std::chrono::steady_clock::now();
  for (int k = 0; k < n && ros::ok(); ++k) {
    if (!client.isValid()) client = nh.serviceClient<Srv>(kNode + "/" + name, true);
    if (before) before(r);
    Srv srv;
    make(r, srv.request);
    ++run.sent;
    if (!client.call(srv)) {
      ++run.call_failed;
      continue;
    }
    if (srv.response.success) {
      ++run.succeeded;
    } else if (srv.response.message.empty()) {
      ++run.no_message;
    } else {
      ++run.refused;
    }
  }
  run.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return run;
}

// The same for std_srvs (their responses also have success and message).
template <class Srv>
ServiceRun fuzz_std(const std::string& name, int n, std::uint64_t seed,
                    const std::function<void(Random&, typename Srv::Request&)>& make) {
  return fuzz_service<Srv>(name, n, seed, make);
}

InteractiveMarkerFeedback random_feedback(Random& r) {
  static const std::vector<std::string> markers = {"cloth", "cube", "cloth/pin/0", "cloth/pin/19",
                                                   "cube/pin/0", "rope"};
  InteractiveMarkerFeedback f;
  f.header.frame_id = r.chance(0.8) ? "world" : r.name(kFrames);
  f.header.stamp = ros::Time::now();
  f.client_id = r.chance(0.9) ? "/fuzz" : r.bytes(8);
  f.marker_name = r.chance(0.9) ? markers[static_cast<std::size_t>(r.below(6))] : r.name(kBodies);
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

TEST(FuzzNode, RandomRequestsAndFeedbackNeverCrashOrPublishNonFinite) {
  ros::NodeHandle nh;
  ros::NodeHandle pnh("~");
  int per_service = 10000, feedback = 100000, seed = 1;
  double feedback_rate_hz = 5000.0;
  pnh.param("requests_per_service", per_service, per_service);
  pnh.param("feedback", feedback, feedback);
  pnh.param("feedback_rate", feedback_rate_hz, feedback_rate_hz);
  pnh.param("seed", seed, seed);

  ASSERT_TRUE(ros::service::waitForService(kNode + "/detach", ros::Duration(30.0)));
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

  using mss::Attach;
  using mss::Cut;
  using mss::Detach;
  using mss::Grab;
  using mss::LoadScene;
  using mss::NearestNode;
  using mss::Pin;
  using mss::Release;
  using mss::SetIntegrator;
  using mss::Step;
  const std::uint64_t s = static_cast<std::uint64_t>(seed) * 1000;
  // Now and then a valid grab (attach) of one of nodes 0..7 of the cloth right before a
  // ~release (~detach), so that their success path is fuzzed too (between the two calls other
  // threads may reset or reload; then the release is refused, which is fine).
  const std::function<void(Random&)> grab_first = [&nh](Random& r) {
    if (!r.chance(0.2)) return;
    static thread_local ros::ServiceClient c = nh.serviceClient<Grab>(kNode + "/grab", true);
    Grab g;
    g.request.body = "cloth";
    g.request.node = r.below(8);
    g.request.target.z = 1.0;
    c.call(g);
  };
  const std::function<void(Random&)> attach_first = [&nh](Random& r) {
    if (!r.chance(0.2)) return;
    static thread_local ros::ServiceClient c = nh.serviceClient<Attach>(kNode + "/attach", true);
    Attach a;
    a.request.body = "cloth";
    a.request.nodes = {r.below(8)};
    a.request.frame_id = "world";
    c.call(a);
  };
  std::vector<std::function<ServiceRun()>> jobs = {
      [&] { return fuzz_service<Pin>("pin", per_service, s + 1, [](Random& r, Pin::Request& q) {
              q.body = r.name(kBodies);
              q.nodes = r.indices();
              q.pinned = r.chance(0.6);
              const std::size_t n = r.chance(0.7) ? 0 : (r.chance(0.7) ? q.nodes.size() : r.below(5));
              for (std::size_t k = 0; k < n; ++k) q.positions.push_back(r.point(1.5));
            }); },
      [&] { return fuzz_service<Grab>("grab", per_service, s + 2, [](Random& r, Grab::Request& q) {
              q.body = r.name(kBodies);
              q.node = r.chance(0.3) ? r.below(8) : r.index();  // ~release asks for nodes 0..7
              q.target = r.point(1.5);
            }); },
      [&] { return fuzz_service<Release>("release", per_service, s + 3,
                                         [](Random& r, Release::Request& q) {
              q.body = r.name(kBodies);
              q.node = r.chance(0.5) ? r.below(8) : r.index();
            }, grab_first); },
      [&] { return fuzz_service<Cut>("cut", per_service, s + 4, [](Random& r, Cut::Request& q) {
              q.body = r.name(kBodies);
              q.nodes = r.indices();
              if (q.nodes.size() > 3 && r.chance(0.9)) q.nodes.resize(3);  // keep some cloth
            }); },
      [&] { return fuzz_service<NearestNode>("nearest_node", per_service, s + 5,
                                             [](Random& r, NearestNode::Request& q) {
              q.point = r.point(1.5);
            }); },
      [&] { return fuzz_service<Step>("step", per_service, s + 6, [](Random& r, Step::Request& q) {
              switch (r.below(8)) {
                case 0: q.steps = 0; break;
                case 1: q.steps = -1; break;
                case 2: q.steps = INT_MIN; break;
                case 3: q.steps = INT_MAX; break;
                case 4: q.steps = 100001; break;
                default: q.steps = 1 + r.below(5); break;
              }
            }); },
      [&] { return fuzz_service<LoadScene>("load_scene", per_service, s + 7,
                                           [](Random& r, LoadScene::Request& q) {
              q.path = scene_path(r);
              // A valid load rebuilds the scene and re-advertises topics: 1 in ~40 requests.
              if ((q.path.find("cloth.yaml") != std::string::npos ||
                   q.path.find("cube.yaml") != std::string::npos) &&
                  q.path.find('\0') == std::string::npos && r.chance(0.7))
                q.path = "/etc/passwd";
            }); },
      [&] { return fuzz_std<std_srvs::Trigger>("reset", per_service, s + 8,
                                               [](Random&, std_srvs::Trigger::Request&) {}); },
      [&] { return fuzz_std<std_srvs::SetBool>("pause", per_service, s + 9,
                                               [](Random& r, std_srvs::SetBool::Request& q) {
              q.data = r.chance(0.5);
            }); },
      [&] { return fuzz_service<SetIntegrator>("set_integrator", per_service, s + 10,
                                               [](Random& r, SetIntegrator::Request& q) {
              q.integrator = r.chance(0.6) ? kIntegrators[static_cast<std::size_t>(r.below(6))]
                                           : r.name(kIntegrators);
            }); },
      [&] { return fuzz_service<Attach>("attach", per_service, s + 11,
                                        [](Random& r, Attach::Request& q) {
              q.body = r.name(kBodies);
              q.nodes = r.indices();
              q.frame_id = r.name(kFrames);
              q.detach_force = r.chance(0.5) ? r.uniform(0.0, 10.0) : r.value(10.0);
            }); },
      [&] { return fuzz_service<Detach>("detach", per_service, s + 12,
                                        [](Random& r, Detach::Request& q) {
              q.body = r.name(kBodies);
              if (r.chance(0.7)) q.nodes = r.indices();
            }, attach_first); },
  };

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

  // Afterwards: still alive, and valid requests work and show in ~state.
  ros::ServiceClient load = nh.serviceClient<LoadScene>(kNode + "/load_scene");
  ros::ServiceClient pause = nh.serviceClient<std_srvs::SetBool>(kNode + "/pause");
  ros::ServiceClient pin = nh.serviceClient<Pin>(kNode + "/pin");
  LoadScene ls;
  ls.request.path = "package://mass_spring_sim/config/cloth.yaml";
  ASSERT_TRUE(load.call(ls)) << "the node does not answer any more";
  EXPECT_TRUE(ls.response.success) << ls.response.message;
  std_srvs::SetBool run;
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
  for (const ServiceRun& run_k : runs) {
    sent += run_k.sent;
    std::printf("[fuzz] %-15s sent %6lld  success %6lld  refused %6lld  no message %lld  "
                "call failed %lld  %.1f s (%.0f/s)\n",
                run_k.name.c_str(), static_cast<long long>(run_k.sent),
                static_cast<long long>(run_k.succeeded), static_cast<long long>(run_k.refused),
                static_cast<long long>(run_k.no_message), static_cast<long long>(run_k.call_failed),
                run_k.seconds, run_k.sent / std::max(run_k.seconds, 1e-9));
    EXPECT_EQ(run_k.sent, per_service) << run_k.name;
    EXPECT_EQ(run_k.call_failed, 0) << run_k.name << ": calls failed (node died or threw)";
    EXPECT_EQ(run_k.no_message, 0) << run_k.name << ": a refusal without a message";
    // ~reset and ~pause have no input that can be wrong (Trigger; SetBool's bool).
    if (run_k.name != "reset" && run_k.name != "pause") {
      EXPECT_GT(run_k.refused, 0) << run_k.name << ": the fuzzer never hit a refusal";
    }
    EXPECT_GT(run_k.succeeded, 0) << run_k.name << ": the fuzzer never made a valid request";
  }
  std::printf("[fuzz] requests %lld in %.1f s (%.0f/s); feedback %lld in %.1f s (%.0f/s)\n",
              static_cast<long long>(sent), total_s, sent / total_s,
              static_cast<long long>(feedback_sent), feedback_s, feedback_sent / feedback_s);
  std::printf("[fuzz] received:%s\n[fuzz] non-finite:%s (critical_time_step = +inf, allowed: %lld)\n",
              to_string(watch.received()).c_str(), to_string(watch.bad()).c_str(),
              static_cast<long long>(watch.infinite_critical_steps()));
  EXPECT_EQ(feedback_sent, feedback);
  EXPECT_TRUE(watch.bad().empty()) << "non-finite values published:" << to_string(watch.bad());
  const auto received = watch.received();
  for (const char* topic : {"state", "markers", "events", "tf", "interaction/update"})
    EXPECT_GT(received.count(topic) ? received.at(topic) : 0, 0) << "nothing received on " << topic;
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
