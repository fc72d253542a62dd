#include "interaction.h"

#include <ros/console.h>

#include <limits>

#include "conversions.h"

namespace mass_spring_sim {
namespace ros_layer {

namespace {

using visualization_msgs::InteractiveMarker;
using visualization_msgs::InteractiveMarkerControl;
using visualization_msgs::InteractiveMarkerFeedback;
using visualization_msgs::Marker;

// Click spheres are this many node diameters (a quarter of the mean rest length) across: about
// one rest length, so that neighbours overlap and cover the whole body.
constexpr double kClickSphereScale = 6.0;

Eigen::Vector3d to_eigen_pos(const geometry_msgs::Pose& pose) {
  return {pose.position.x, pose.position.y, pose.position.z};
}

geometry_msgs::Pose pose_at(const Eigen::Vector3d& p) {
  geometry_msgs::Pose pose;
  pose.position = to_point(p);
  pose.orientation.w = 1.0;
  return pose;
}

}  // namespace

Interaction::Interaction(ros::NodeHandle& pnh, int max_pin_handles)
    : server_(std::make_unique<interactive_markers::InteractiveMarkerServer>(
          pnh.resolveName("interaction"), "", false)),
      max_pin_handles_(max_pin_handles) {}

void Interaction::set_drag_mode(DragMode mode, EyeLookup eye) {
  drag_mode_ = mode;
  eye_ = std::move(eye);
}

std::string Interaction::pin_marker_name(const std::string& body, int node) {
  return body + "/pin/" + std::to_string(node);
}

void Interaction::set_world(const World& world, const MarkerBuilder& markers,
                            const std::string& frame_id) {
  world_ = &world;
  markers_ = &markers;
  frame_id_ = frame_id;
  drag_ = Drag();
  dragged_pin_.clear();
  handles_.clear();
  pending_.clear();
  server_->clear();

  // One menu for every body; the entry tells the action, the marker name the body.
  menu_ = interactive_markers::MenuHandler();
  auto menu_cb = [this](const visualization_msgs::InteractiveMarkerFeedbackConstPtr& f) {
    const int b = world_->model().find_body(f->marker_name);
    if (b >= 0 && accept(*f)) on_menu(b, f);
  };
  pin_entry_ = menu_.insert("Pin here", menu_cb);
  unpin_entry_ = menu_.insert("Unpin", menu_cb);
  cut_entry_ = menu_.insert("Cut here", menu_cb);
  release_entry_ = menu_.insert("Release", menu_cb);

  update_pin_handles();  // first: the body click targets leave out nodes with a handle
  for (int b = 0; b < static_cast<int>(world.model().bodies.size()); ++b) insert_body_marker(b);
  server_->applyChanges();
}

void Interaction::insert_body_marker(int b) {
  const State& s = world_->state();
  const Body& body = world_->model().bodies[static_cast<std::size_t>(b)];
  const double d = markers_->node_diameter(b);  // a quarter of the mean rest length

  InteractiveMarker im;
  im.header.frame_id = frame_id_;
  im.name = body.name;
  im.description = body.name;
  im.scale = 1.0f;
  // Shapes are given relative to the marker pose. At rest the marker sits at the frame origin,
  // so they are in frame coordinates and a drag's displacement is the marker position.
  const bool dragged = drag_.active && drag_.body == b;
  im.pose = pose_at(dragged ? drag_.pose_current : Eigen::Vector3d::Zero());

  InteractiveMarkerControl control;
  control.name = "drag";  // same name in every update: rviz keeps a drag in progress
  control.interaction_mode = InteractiveMarkerControl::MOVE_3D;
  control.always_visible = true;
  control.orientation.w = 1.0;

  // Click targets: a faint sphere about one rest length across on every live node, so the
  // spheres overlap and cover the body, and stand in front of everything ~markers draws there.
  // What rviz's Interact tool picks (checked under Xvfb): a transparent shape in front of
  // opaque ones wins, but not one in front of other transparent shapes; so ~markers are all
  // opaque (markers.cpp). Pinned nodes with a handle are left out so the handle can be picked.
  // While a body is dragged only the grabbed node's sphere is kept: rviz moves the whole
  // marker with the mouse, and that one sphere is exactly where the grabbed node goes.
  Marker nodes;
  nodes.type = Marker::SPHERE_LIST;
  nodes.pose.orientation.w = 1.0;
  nodes.scale.x = nodes.scale.y = nodes.scale.z = kClickSphereScale * d;
  nodes.color = rgba(0.7f, 0.85f, 1.0f, 0.08f);
  if (dragged) {
    nodes.points.push_back(to_point(drag_.node_start - drag_.pose_start));
  } else {
    for (int n = body.first_node; n < body.first_node + body.node_count; ++n) {
      const Eigen::Vector3d x = s.x.col(n);
      if (!s.alive[static_cast<std::size_t>(n)] || !x.allFinite()) continue;
      if (handles_.count(pin_marker_name(body.name, n - body.first_node)) != 0) continue;
      nodes.points.push_back(to_point(x));
    }
  }
  if (nodes.points.empty()) {  // rviz ignores a marker without shapes: keep an invisible one
    nodes.points.push_back(to_point(Eigen::Vector3d::Zero()));
    nodes.color.a = 0.0f;
  }
  control.markers.push_back(nodes);
  im.controls.push_back(control);

  server_->insert(im, [this, b](const visualization_msgs::InteractiveMarkerFeedbackConstPtr& f) {
    on_body_feedback(b, f);
  });
  menu_.apply(*server_, im.name);
}

void Interaction::update_pin_handles() {
  const Model& model = world_->model();
  const State& s = world_->state();
  std::map<std::string, Eigen::Vector3d> wanted;
  std::map<std::string, std::pair<int, int>> where;  // name -> (body, local node)
  for (int b = 0; b < static_cast<int>(model.bodies.size()); ++b) {
    const Body& body = model.bodies[static_cast<std::size_t>(b)];
    for (int n = 0; n < body.node_count; ++n) {
      if (static_cast<int>(wanted.size()) >= max_pin_handles_) break;
      const int g = body.first_node + n;
      const auto k = static_cast<std::size_t>(g);
      if (!s.pinned[k] || !s.alive[k]) continue;
      const Eigen::Vector3d x = s.x.col(g);
      if (!x.allFinite()) continue;
      const std::string name = pin_marker_name(body.name, n);
      wanted[name] = x;
      where[name] = {b, n};
    }
  }
  // Remove handles of nodes no longer pinned.
  for (auto it = handles_.begin(); it != handles_.end();) {
    if (wanted.count(it->first) == 0 && it->first != dragged_pin_) {
      server_->erase(it->first);
      it = handles_.erase(it);
    } else {
      ++it;
    }
  }
  for (const auto& w : wanted) {
    if (w.first == dragged_pin_) continue;  // rviz owns its pose while dragging
    auto it = handles_.find(w.first);
    if (it != handles_.end()) {
      if ((it->second - w.second).norm() > 1e-9) {
        server_->setPose(w.first, pose_at(w.second));
        it->second = w.second;
      }
      continue;
    }
    const int b = where[w.first].first;
    const int n = where[w.first].second;
    InteractiveMarker im;
    im.header.frame_id = frame_id_;
    im.name = w.first;
    im.description = "";
    im.pose = pose_at(w.second);
    im.scale = static_cast<float>(4.0 * markers_->node_diameter(b));
    InteractiveMarkerControl control;
    control.name = "move_pin";
    control.interaction_mode = InteractiveMarkerControl::MOVE_3D;
    control.always_visible = true;
    control.orientation.w = 1.0;
    Marker handle;
    handle.type = Marker::CUBE;
    handle.pose.orientation.w = 1.0;
    const double size = 2.5 * markers_->node_diameter(b);
    handle.scale.x = handle.scale.y = handle.scale.z = size;
    handle.color = rgba(1.0f, 0.45f, 0.0f, 1.0f);  // opaque, to win rviz's pick
    control.markers.push_back(handle);
    im.controls.push_back(control);
    server_->insert(im,
                    [this, b, n](const visualization_msgs::InteractiveMarkerFeedbackConstPtr& f) {
                      on_pin_feedback(b, n, f);
                    });
    handles_[w.first] = w.second;
  }
}

void Interaction::update() {
  if (world_ == nullptr) return;
  update_pin_handles();
  for (int b = 0; b < static_cast<int>(world_->model().bodies.size()); ++b)
    if (!(drag_.active && drag_.body == b)) insert_body_marker(b);
  server_->applyChanges();
}

std::vector<Command> Interaction::take_commands() {
  std::vector<Command> out;
  out.swap(pending_);
  return out;
}

int Interaction::nearest_in_body(int b, const Eigen::Vector3d& p, bool pinned_only) const {
  const Body& body = world_->model().bodies[static_cast<std::size_t>(b)];
  const State& s = world_->state();
  int best = -1;
  double best_d = std::numeric_limits<double>::infinity();
  for (int n = 0; n < body.node_count; ++n) {
    const int g = body.first_node + n;
    const auto k = static_cast<std::size_t>(g);
    if (!s.alive[k] || (pinned_only && !s.pinned[k])) continue;
    const double d = (s.x.col(g) - p).squaredNorm();
    if (d < best_d) {
      best_d = d;
      best = n;
    }
  }
  return best;
}

int Interaction::pick(int b, const Eigen::Vector3d& p, bool pinned_only) const {
  Eigen::Vector3d eye;
  if (drag_mode_ != DragMode::kPaper || !eye_ || !eye_(&eye)) {
    if (drag_mode_ == DragMode::kPaper)
      ROS_WARN_THROTTLE(5.0, "interaction: drag_mode paper without the camera's tf frame "
                             "(~camera_frame): picking the node nearest the point under the "
                             "cursor");
    return nearest_in_body(b, p, pinned_only);
  }
  const Body& body = world_->model().bodies[static_cast<std::size_t>(b)];
  const State& s = world_->state();
  std::vector<Eigen::Vector3d> points;
  std::vector<int> local;
  for (int n = 0; n < body.node_count; ++n) {
    const auto k = static_cast<std::size_t>(body.first_node + n);
    if (!s.alive[k] || (pinned_only && !s.pinned[k])) continue;
    points.push_back(s.x.col(body.first_node + n));
    local.push_back(n);
  }
  const int k = nearest_to_ray(points, eye, p);
  return k < 0 ? -1 : local[static_cast<std::size_t>(k)];
}

Status Interaction::check_feedback(const InteractiveMarkerFeedback& f) const {
  if (f.header.frame_id != frame_id_) {
    return Status::error("feedback on '" + f.marker_name + "': header.frame_id '" +
                         f.header.frame_id + "' is not the markers' frame '" + frame_id_ + "'");
  }
  if (Status st = check_pose(f.pose, "pose"); !st)
    return Status::error("feedback on '" + f.marker_name + "': " + st.message);
  if (f.mouse_point_valid) {
    if (Status st = check_position(to_eigen(f.mouse_point), "mouse_point"); !st)
      return Status::error("feedback on '" + f.marker_name + "': " + st.message);
  }
  return Status::success();
}

bool Interaction::accept(const InteractiveMarkerFeedback& f) {
  const Status st = check_feedback(f);
  if (st) return true;
  ++rejected_feedback_;
  ROS_WARN_THROTTLE(1.0, "interaction: %s; ignored (%lld so far)", st.message.c_str(),
                    static_cast<long long>(rejected_feedback_));
  restore_pose(f.marker_name);
  return false;
}

void Interaction::restore_pose(const std::string& marker) {
  const auto h = handles_.find(marker);
  if (h != handles_.end()) {
    server_->setPose(marker, pose_at(h->second));
    return;
  }
  const int b = world_->model().find_body(marker);
  if (b < 0) return;
  server_->setPose(marker, pose_at(drag_.active && drag_.body == b ? drag_.pose_current
                                                                  : Eigen::Vector3d::Zero()));
}

void Interaction::start_drag(int b, const InteractiveMarkerFeedback& f) {
  const std::string& name = world_->model().bodies[static_cast<std::size_t>(b)].name;
  const Eigen::Vector3d click = to_eigen(f.mouse_point);
  const int n = pick(b, click, false);
  if (n < 0) return;
  // A press while another drag is on (a lost MOUSE_UP): that drag ends here, released.
  if (drag_.active) {
    if (!drag_.pin)
      pending_.push_back(
          Command{Command::Type::kRelease,
                  world_->model().bodies[static_cast<std::size_t>(drag_.body)].name,
                  {drag_.node},
                  {}});
    const int previous = drag_.body;
    drag_ = Drag();
    if (previous != b) insert_body_marker(previous);
  }
  drag_.active = true;
  drag_.marker = name;
  drag_.body = b;
  drag_.node = n;
  const int g = world_->model().bodies[static_cast<std::size_t>(b)].first_node + n;
  drag_.node_start = drag_anchor(drag_mode_, world_->state().x.col(g), click);
  drag_.pose_start = drag_.pose_current = to_eigen_pos(f.pose);
  // A pinned node (its handle may be hidden behind the body's click targets) is dragged by
  // moving its pin, and stays pinned where it is let go.
  drag_.pin = world_->state().pinned[static_cast<std::size_t>(g)] != 0;
  pending_.push_back(Command{drag_.pin ? Command::Type::kPin : Command::Type::kGrab, name, {n},
                             {drag_.node_start}});
  insert_body_marker(b);  // only the grabbed node's sphere follows the mouse
  server_->applyChanges();
}

void Interaction::on_body_feedback(int b,
                                   const visualization_msgs::InteractiveMarkerFeedbackConstPtr& f) {
  if (!accept(*f)) return;
  const std::string& name = world_->model().bodies[static_cast<std::size_t>(b)].name;
  switch (f->event_type) {
    case InteractiveMarkerFeedback::MOUSE_DOWN: {
      if (!f->mouse_point_valid) {
        ROS_WARN_THROTTLE(1.0, "interaction: click on '%s' without a 3-D point, ignored",
                          name.c_str());
        return;
      }
      start_drag(b, *f);
      break;
    }
    case InteractiveMarkerFeedback::POSE_UPDATE: {
      if (!drag_.active || drag_.body != b) return;
      const Eigen::Vector3d target =
          drag_target(drag_.node_start, drag_.pose_start, to_eigen_pos(f->pose));
      if (!target.allFinite()) return;
      drag_.pose_current = to_eigen_pos(f->pose);
      pending_.push_back(Command{drag_.pin ? Command::Type::kPin : Command::Type::kGrab, name,
                                 {drag_.node}, {target}});
      break;
    }
    case InteractiveMarkerFeedback::MOUSE_UP: {
      if (!drag_.active || drag_.body != b) return;
      if (!drag_.pin) pending_.push_back(Command{Command::Type::kRelease, name, {drag_.node}, {}});
      drag_ = Drag();
      insert_body_marker(b);  // back to the origin with every node
      server_->applyChanges();
      break;
    }
    default:
      break;
  }
}

void Interaction::on_pin_feedback(int b, int n,
                                  const visualization_msgs::InteractiveMarkerFeedbackConstPtr& f) {
  if (!accept(*f)) return;
  const std::string& body = world_->model().bodies[static_cast<std::size_t>(b)].name;
  const Eigen::Vector3d p = to_eigen_pos(f->pose);
  switch (f->event_type) {
    case InteractiveMarkerFeedback::MOUSE_DOWN:
      dragged_pin_ = f->marker_name;
      break;
    case InteractiveMarkerFeedback::POSE_UPDATE:
    case InteractiveMarkerFeedback::MOUSE_UP:
      if (p.allFinite()) pending_.push_back(Command{Command::Type::kPin, body, {n}, {p}});
      if (f->event_type == InteractiveMarkerFeedback::MOUSE_UP) dragged_pin_.clear();
      break;
    default:
      break;
  }
}

void Interaction::on_menu(int b, const visualization_msgs::InteractiveMarkerFeedbackConstPtr& f) {
  if (f->event_type != InteractiveMarkerFeedback::MENU_SELECT) return;
  const Body& body = world_->model().bodies[static_cast<std::size_t>(b)];
  const State& s = world_->state();
  if (f->menu_entry_id == release_entry_) {
    for (int n = 0; n < body.node_count; ++n)
      if (s.grabbed[static_cast<std::size_t>(body.first_node + n)])
        pending_.push_back(Command{Command::Type::kRelease, body.name, {n}, {}});
    return;
  }
  if (!f->mouse_point_valid) {
    ROS_WARN_THROTTLE(1.0, "interaction: menu on '%s' without a 3-D point, ignored",
                      body.name.c_str());
    return;
  }
  const Eigen::Vector3d p = to_eigen(f->mouse_point);
  if (f->menu_entry_id == pin_entry_) {
    const int n = pick(b, p, false);
    if (n >= 0) pending_.push_back(Command{Command::Type::kPin, body.name, {n}, {}});
  } else if (f->menu_entry_id == unpin_entry_) {
    const int n = pick(b, p, true);
    if (n >= 0) pending_.push_back(Command{Command::Type::kUnpin, body.name, {n}, {}});
  } else if (f->menu_entry_id == cut_entry_) {
    const int n = pick(b, p, false);
    if (n >= 0) pending_.push_back(Command{Command::Type::kCut, body.name, {n}, {}});
  }
}

}  // namespace ros_layer
}  // namespace mass_spring_sim
