#include "markers.h"

#include <algorithm>
#include <cmath>

#include "conversions.h"

namespace mass_spring_sim {
namespace ros_layer {

namespace {

using visualization_msgs::Marker;

// Sets every field of a reused marker; its point and colour lists are emptied, not freed.
void reset_marker(Marker& m, const std::string& frame_id, const ros::Time& stamp,
                  const std::string& ns, int type, double scale, const std_msgs::ColorRGBA& color) {
  m.header.frame_id = frame_id;
  m.header.stamp = stamp;
  m.ns = ns;
  m.id = 0;
  m.type = type;
  m.action = Marker::ADD;
  m.pose = geometry_msgs::Pose();
  m.pose.orientation.w = 1.0;
  m.scale.x = scale;
  m.scale.y = scale;
  m.scale.z = scale;
  m.color = color;
  m.points.clear();
  m.colors.clear();
}

// Empty lists are sent as DELETE of the same namespace and id: the part disappears in rviz.
void finish(Marker& m) {
  if (m.points.empty()) {
    m.action = Marker::DELETE;
    m.colors.clear();
  }
}

// Made once: a build copies the name, never makes it.
const std::string& contacts_namespace() {
  static const std::string ns = "contacts";
  return ns;
}

// A DELETEALL (once per new scene).
void delete_all(const std::string& frame_id, const ros::Time& stamp, Marker& m) {
  m = Marker();
  m.header.frame_id = frame_id;
  m.header.stamp = stamp;
  m.action = Marker::DELETEALL;
  m.pose.orientation.w = 1.0;
}

// The nodes in contact, red, larger than the first body's nodes (diameter d).
void contacts_list(const MarkerInput& in, double d, const std::string& frame_id,
                   const ros::Time& stamp, Marker& m) {
  reset_marker(m, frame_id, stamp, contacts_namespace(), Marker::SPHERE_LIST, 1.5 * d,
               rgba(1.0f, 0.1f, 0.1f));
  for (int n : in.contact_nodes) {
    const Eigen::Vector3d p = in.x.col(n);
    if (p.allFinite()) m.points.push_back(to_point(p));
  }
}

// The five lists of a body, in this order in the array.
enum List { kSprings = 0, kSurface, kNodes, kPinned, kGrabbed, kLists };

// Strain colour: blue (compressed) -> white (rest) -> red (stretched), saturating at |scale|.
std_msgs::ColorRGBA strain_color(double strain, double scale) {
  const auto t = static_cast<float>(std::min(1.0, std::abs(strain) / scale));
  if (strain >= 0.0) return rgba(1.0f, 1.0f - t, 1.0f - t);
  return rgba(1.0f - t, 1.0f - t, 1.0f);
}

}  // namespace

void capture(const World& world, MarkerInput& out, const MarkerStyle& style) {
  const State& s = world.state();
  out.x = s.x;
  out.alive = s.alive;
  out.pinned = s.pinned;
  out.grabbed = s.grabbed;
  if (style.springs) {
    const Springs& active = world.active_springs();
    out.spring_i = active.i;
    out.spring_j = active.j;
    out.rest_length_m = active.rest_length;
  } else {
    out.spring_i.clear();
    out.spring_j.clear();
    out.rest_length_m.clear();
  }
  if (style.contacts) {
    out.contact_nodes = world.contact_nodes();
  } else {
    out.contact_nodes.clear();
  }
  const std::vector<int>& live = world.live_triangles();
  out.triangles.resize(live.size());
  const auto& all = world.model().triangles;
  for (std::size_t k = 0; k < live.size(); ++k)
    out.triangles[k] = all[static_cast<std::size_t>(live[k])];
}

MarkerBuilder::MarkerBuilder(const Model& model, MarkerStyle style)
    : style_(style), node_body_(node_to_body(model)) {
  node_diameter_m_.assign(model.bodies.size(), 0.02);
  for (std::size_t b = 0; b < model.bodies.size(); ++b) {
    const Body& body = model.bodies[b];
    for (const char* list : {"/springs", "/surface", "/nodes", "/pinned", "/grabbed"}) {
      namespaces_.push_back(body.name + list);  // made once: a build copies, never concatenates
    }
    double sum = 0.0;
    int count = 0;
    for (int s = body.first_spring; s < body.first_spring + body.spring_count; ++s) {
      const double l0 = model.springs.rest_length[static_cast<std::size_t>(s)];
      if (l0 > 0.0 && std::isfinite(l0)) {
        sum += l0;
        ++count;
      }
    }
    if (count > 0) node_diameter_m_[b] = 0.25 * sum / count;
  }
}

void MarkerBuilder::build(const World& world, const std::string& frame_id,
                          const ros::Time& stamp, bool delete_all_first,
                          visualization_msgs::MarkerArray& out) const {
  MarkerInput in;
  capture(world, in, style_);
  build(in, frame_id, stamp, delete_all_first, out);
}

void MarkerBuilder::build(const MarkerInput& in, const std::string& frame_id,
                          const ros::Time& stamp, bool delete_all_first,
                          visualization_msgs::MarkerArray& out) const {
  const std::size_t nb = namespaces_.size() / kLists;
  const std::size_t first = delete_all_first ? 1 : 0;
  out.markers.resize(first + kLists * nb + (style_.contacts ? 1 : 0));
  if (delete_all_first) delete_all(frame_id, stamp, out.markers[0]);
  const auto list = [&](std::size_t b, List l) -> Marker& {
    return out.markers[first + kLists * b + l];
  };
  for (std::size_t b = 0; b < nb; ++b) {
    const auto ns = [&](List l) -> const std::string& { return namespaces_[kLists * b + l]; };
    const double d = node_diameter_m_[b];
    reset_marker(list(b, kSprings), frame_id, stamp, ns(kSprings), Marker::LINE_LIST,
                 0.2 * d, rgba(1.0f, 1.0f, 1.0f));
    // Opaque on purpose: rviz's Interact tool cannot pick the interaction layer's faint click
    // spheres in front of a transparent shape (interaction.cpp).
    reset_marker(list(b, kSurface), frame_id, stamp, ns(kSurface), Marker::TRIANGLE_LIST, 1.0,
                 rgba(0.35f, 0.65f, 1.0f, 1.0f));
    reset_marker(list(b, kNodes), frame_id, stamp, ns(kNodes), Marker::SPHERE_LIST, d,
                 rgba(0.85f, 0.85f, 0.85f));
    reset_marker(list(b, kPinned), frame_id, stamp, ns(kPinned), Marker::SPHERE_LIST,
                 1.8 * d, rgba(1.0f, 0.45f, 0.0f));
    reset_marker(list(b, kGrabbed), frame_id, stamp, ns(kGrabbed), Marker::SPHERE_LIST,
                 2.2 * d, rgba(1.0f, 1.0f, 0.0f));
  }

  const Matrix3Xd& x = in.x;
  const std::size_t springs = style_.springs ? in.spring_i.size() : 0;
  for (std::size_t k = 0; k < springs; ++k) {
    const int i = in.spring_i[k];
    const int j = in.spring_j[k];
    const Eigen::Vector3d xi = x.col(i);
    const Eigen::Vector3d xj = x.col(j);
    if (!xi.allFinite() || !xj.allFinite()) continue;
    const double l0 = in.rest_length_m[k];
    // Strain (l - l0) / l0 [-], the colour's measure.
    const double strain = l0 > 0.0 ? (xi - xj).norm() / l0 - 1.0 : 0.0;
    Marker& m = list(static_cast<std::size_t>(node_body_[static_cast<std::size_t>(i)]), kSprings);
    const std_msgs::ColorRGBA c = strain_color(strain, style_.strain_color_scale);
    m.points.push_back(to_point(xi));
    m.points.push_back(to_point(xj));
    m.colors.push_back(c);
    m.colors.push_back(c);
  }

  for (const auto& tri : in.triangles) {
    const Eigen::Vector3d a = x.col(tri[0]), b = x.col(tri[1]), c = x.col(tri[2]);
    if (!a.allFinite() || !b.allFinite() || !c.allFinite()) continue;
    Marker& m =
        list(static_cast<std::size_t>(node_body_[static_cast<std::size_t>(tri[0])]), kSurface);
    m.points.push_back(to_point(a));
    m.points.push_back(to_point(b));
    m.points.push_back(to_point(c));
    // Per-vertex colours switch rviz's lighting off for the list: without normals a lit
    // triangle list is black from one side.
    m.colors.insert(m.colors.end(), 3, m.color);
  }

  for (Eigen::Index n = 0; n < x.cols(); ++n) {
    const auto k = static_cast<std::size_t>(n);
    if (!in.alive[k]) continue;
    const Eigen::Vector3d p3 = x.col(n);
    if (!p3.allFinite()) continue;
    const auto b = static_cast<std::size_t>(node_body_[k]);
    const geometry_msgs::Point p = to_point(p3);
    if (style_.nodes) list(b, kNodes).points.push_back(p);
    if (in.pinned[k]) list(b, kPinned).points.push_back(p);
    if (in.grabbed[k]) list(b, kGrabbed).points.push_back(p);
  }

  if (style_.contacts) {
    contacts_list(in, node_diameter_m_.empty() ? 0.02 : node_diameter_m_[0], frame_id, stamp,
                  out.markers.back());
  }

  for (std::size_t m = first; m < out.markers.size(); ++m) finish(out.markers[m]);
}

}  // namespace ros_layer
}  // namespace mass_spring_sim
