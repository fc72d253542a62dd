// Live tuning with dynamic_reconfigure (cfg/Tuning.cfg, cfg/BodyTuning.cfg):
//   ~tuning          environment_damping [1/s], safety_factor, integrator, paused
//   ~tuning/<body>   stiffness_scale, damping_scale of that body's springs (one server per body)
// The servers always show the values in force: the World's (scene values until tuned) and the
// node's pause. A change is checked by the World first; when any field of a request is rejected,
// nothing of that request is applied, the rejection is reported (rosout warning naming the field,
// diagnostics) and the config goes back to the values in force. Every applied change goes on
// ~events: "tune" (with the new values), or the node's own "pause" / "resume" /
// "set_integrator", the same events as the ~pause and ~set_integrator services.
//
// Threading: the servers' set_parameters callbacks are served by the node's ros::spinOnce(), on
// the single simulation thread, between two steps (see SimulationNode), so they call the
// World's validated setters directly. The recursive mutex given to each server is there only so
// that updateConfig() is allowed; nothing else takes it, it is never contended.
#pragma once

#include <dynamic_reconfigure/server.h>
#include <ros/node_handle.h>

#include <boost/thread/recursive_mutex.hpp>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "mass_spring_sim/BodyTuningConfig.h"
#include "mass_spring_sim/TuningConfig.h"
#include "mass_spring_sim/core/checks.h"
#include "mass_spring_sim/core/session.h"
#include "mass_spring_sim/core/world.h"

namespace mass_spring_sim {
namespace ros_layer {

class Tuning {
 public:
  // What belongs to the node: its event stream and its pause / integrator switch (which publish
  // their own events and call refresh()).
  struct Hooks {
    std::function<bool()> paused;
    std::function<void(bool)> set_paused;
    std::function<Status(const std::string&)> set_integrator;
    // Applies a world command and publishes its event (replayable); an error changes nothing.
    std::function<Status(const Command&)> execute;
  };

  Tuning(const ros::NodeHandle& private_nh, Hooks hooks);

  // A new world (start, ~load_scene): one ~tuning/<body> server per body of its scene, and every
  // config shows the new world's values. The server of a body the old scene had too (by name)
  // stays: its service never goes away, a call waiting for the load is answered, and clients
  // keep their connection; the servers of bodies gone are removed. `world` must outlive the
  // next set_world().
  void set_world(const World& world);
  // After something else changed a tuned value (~pause, ~set_integrator): the servers publish
  // the values in force again, so that dynparam shows the truth.
  void refresh();
  // The last rejected request, "" if none: for diagnostics.
  const std::string& last_rejection() const { return last_rejection_; }

 private:
  using GlobalServer = dynamic_reconfigure::Server<TuningConfig>;
  using BodyServer = dynamic_reconfigure::Server<BodyTuningConfig>;
  struct BodyEntry {
    std::string name;              // the body's, and the server's namespace ~tuning/<name>
    boost::recursive_mutex mutex;  // declared before the server: destroyed after it
    std::unique_ptr<BodyServer> server;
  };

  void on_global(TuningConfig& config, std::uint32_t level);
  // `body` by name: a server outlives scene loads, and its body's index may change.
  void on_body(const std::string& body, BodyTuningConfig& config, std::uint32_t level);
  TuningConfig global_in_force() const;
  BodyTuningConfig body_in_force(std::size_t body) const;
  void reject(const std::string& server, const std::string& why);

  ros::NodeHandle pnh_;
  Hooks hooks_;
  const World* world_ = nullptr;
  boost::recursive_mutex global_mutex_;
  std::unique_ptr<GlobalServer> global_;
  std::vector<std::unique_ptr<BodyEntry>> bodies_;  // index = body index; null: invalid name
  bool in_callback_ = false;  // a server callback is running: it sets its config itself
  std::string last_rejection_;
};

}  // namespace ros_layer
}  // namespace mass_spring_sim
