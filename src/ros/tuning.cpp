#include "tuning.h"

#include <ros/console.h>

#include <map>


namespace mass_spring_sim {
namespace ros_layer {

Tuning::Tuning(const ros::NodeHandle& pnh, Hooks hooks) : pnh_(pnh), hooks_(std::move(hooks)) {}

void Tuning::set_world(const World& world) {
  world_ = &world;
  const std::vector<Body>& bodies = world.model().bodies;
  // The servers of the old scene's bodies, by name. Re-creating the server of a body the new
  // scene has too would take its service away for a while (unadvertised, then the new server's
  // parameter traffic with the master, then advertised again): calls in flight were dropped and
  // calls meanwhile found no server, on every ~load_scene, even of the same scene. It stays.
  std::map<std::string, std::unique_ptr<BodyEntry>> kept;
  for (std::unique_ptr<BodyEntry>& entry : bodies_) {
    if (entry) kept[entry->name] = std::move(entry);
  }
  bodies_.clear();
  for (auto it = kept.begin(); it != kept.end();) {  // the bodies gone: their servers go first
    bool stays = false;
    for (const Body& body : bodies) stays = stays || body.name == it->first;
    it = stays ? std::next(it) : kept.erase(it);
  }
  for (std::size_t b = 0; b < bodies.size(); ++b) {
    const std::string& name = bodies[b].name;
    std::unique_ptr<BodyEntry> entry;
    if (auto it = kept.find(name); it != kept.end()) {
      entry = std::move(it->second);
      entry->server->updateConfig(body_in_force(b));  // the new world's values
    } else {
      entry = std::make_unique<BodyEntry>();
      entry->name = name;
      try {
        entry->server =
            std::make_unique<BodyServer>(entry->mutex, ros::NodeHandle(pnh_, "tuning/" + name));
      } catch (const ros::InvalidNameException& e) {
        ROS_WARN("no ~tuning server for body '%s': %s", name.c_str(), e.what());
        entry.reset();
      }
      if (entry) {
        // The server starts from its defaults or from leftover parameters of an earlier run:
        // show the values in force before the callback is attached (it is called at once).
        entry->server->updateConfig(body_in_force(b));
        entry->server->setCallback([this, name](BodyTuningConfig& config, std::uint32_t level) {
          on_body(name, config, level);
        });
      }
    }
    bodies_.push_back(std::move(entry));
  }
  if (!global_) {
    global_ = std::make_unique<GlobalServer>(global_mutex_, ros::NodeHandle(pnh_, "tuning"));
    global_->updateConfig(global_in_force());
    global_->setCallback(
        [this](TuningConfig& config, std::uint32_t level) { on_global(config, level); });
  } else {
    global_->updateConfig(global_in_force());
  }
}

void Tuning::refresh() {
  if (in_callback_ || !world_) return;  // the running callback returns the values in force
  if (global_) global_->updateConfig(global_in_force());
  for (std::size_t b = 0; b < bodies_.size(); ++b)
    if (bodies_[b]) bodies_[b]->server->updateConfig(body_in_force(b));
}

TuningConfig Tuning::global_in_force() const {
  TuningConfig c = TuningConfig::__getDefault__();
  c.environment_damping = world_->environment_damping_per_s();
  c.safety_factor = world_->safety_factor();
  c.integrator = integrator_name(world_->integrator());
  c.paused = hooks_.paused();
  return c;
}

BodyTuningConfig Tuning::body_in_force(std::size_t b) const {
  BodyTuningConfig c = BodyTuningConfig::__getDefault__();
  c.stiffness_scale = world_->stiffness_scale(static_cast<int>(b));
  c.damping_scale = world_->damping_scale(static_cast<int>(b));
  return c;
}

void Tuning::reject(const std::string& server, const std::string& why) {
  last_rejection_ = server + ": " + why;
  ROS_WARN("%s rejected: %s; the values in force are kept", server.c_str(), why.c_str());
}

void Tuning::on_global(TuningConfig& config, std::uint32_t /*level*/) {
  if (!world_) return;
  in_callback_ = true;
  const TuningConfig was = global_in_force();
  // Check every field first: a request with one bad field applies nothing.
  Status st = check_environment_damping(config.environment_damping);
  if (st) st = check_safety_factor(config.safety_factor);
  if (st) st = World::check_integrator(config.integrator);
  if (!st) {
    reject("~tuning", st.message);
  } else {
    // Each change is a command of its own, on ~events like every other (and so replayed).
    if (config.environment_damping != was.environment_damping) {
      Command c;
      c.type = Command::Type::kEnvironmentDamping;
      c.values = {config.environment_damping};
      if (Status s = hooks_.execute(c); !s) reject("~tuning", s.message);
    }
    if (config.safety_factor != was.safety_factor) {
      Command c;
      c.type = Command::Type::kSafetyFactor;
      c.values = {config.safety_factor};
      if (Status s = hooks_.execute(c); !s) reject("~tuning", s.message);
    }
    if (config.integrator != was.integrator) {
      if (Status s = hooks_.set_integrator(config.integrator); !s) reject("~tuning", s.message);
    }
    if (config.paused != was.paused) hooks_.set_paused(config.paused);
  }
  config = global_in_force();  // what the server keeps and answers: the truth
  in_callback_ = false;
}

void Tuning::on_body(const std::string& name, BodyTuningConfig& config, std::uint32_t /*level*/) {
  if (!world_) return;
  const std::vector<Body>& bodies = world_->model().bodies;
  std::size_t b = 0;
  while (b < bodies.size() && bodies[b].name != name) ++b;
  if (b == bodies.size()) return;  // not in this scene (its server is removed with the load)
  in_callback_ = true;
  const BodyTuningConfig was = body_in_force(b);
  if (config.stiffness_scale != was.stiffness_scale || config.damping_scale != was.damping_scale) {
    // k = stiffness_scale * k_scene [N/m], d = damping_scale * d_scene [N s/m]; the World
    // re-estimates the critical step (omega_max ~ sqrt(k / m)) and the automatic step with it.
    Command c;
    c.type = Command::Type::kSpringScale;
    c.body = name;
    c.values = {config.stiffness_scale, config.damping_scale};
    if (Status st = hooks_.execute(c); !st) reject("~tuning/" + name, st.message);
  }
  config = body_in_force(b);
  in_callback_ = false;
}

}  // namespace ros_layer
}  // namespace mass_spring_sim
