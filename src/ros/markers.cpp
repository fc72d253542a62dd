#include "mass_spring_sim/ros/markers.h"

#include <algorithm>
#include <cmath>

#include "mass_spring_sim/ros/conversions.h"

namespace mass_spring_sim {
namespace ros_layer {

namespace {

using visualization_msgs::Marker;

Marker make_marker(const std::string& frame_id, const ros::Time& stamp, const std::string& ns,
                   int type, double scale, const std_msgs::ColorRGBA& color) {
  Marker m;
  m.header.frame_id = frame_id;
  m.header.stamp = stamp;
  m.ns = ns;
  m.id = 0;
  m.type = type;
  m.action = Marker::ADD;
  m.pose.orientation.w = 1.0;
  m.scale.x = scale;
  m.scale.y = scale;
  m.scale.z = scale;
  m.color = color;
  return m;
}

// Empty lists are sent as DELETE of the same namespace and id: the part disappears in rviz.
void finish(Marker& m, visualization_msgs::MarkerArray& out) {
  if (m.points.empty()) {
    m.action = Marker::DELETE;
    m.colors.clear();
  }
  out.markers.push_back(std::move(m));
}

// Strain colour: blue (compressed) -> white (rest) -> red (stretched), saturating at |scale|.
std_msgs::ColorRGBA strain_color(double strain, double scale) {
  const auto t = static_cast<float>(std::min(1.0, std::abs(strain) / scale));
  if (strain >= 0.0) return rgba(1.0f, 1.0f - t, 1.0f - t);
  return rgba(1.0f - t, 1.0f - t, 1.0f);
}

}  // namespace

MarkerBuilder::MarkerBuilder(const Model& model, MarkerStyle style)
    : style_(style), node_body_(node_to_body(model)) {
  node_diameter_m_.assign(model.bodies.size(), 0.02);
  for (std::size_t b = 0; b < model.bodies.size(); ++b) {
    const Body& body = model.bodies[b];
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

void MarkerBuilder::build(const World& world, const std::string& frame_id, const ros::Time& stamp,
                          bool delete_all_first, visualization_msgs::MarkerArray& out) const {
  const Model& model = world.model();
  const State& s = world.state();
  out.markers.clear();
  if (delete_all_first) {
    Marker m;
    m.header.frame_id = frame_id;
    m.header.stamp = stamp;
    m.action = Marker::DELETEALL;
    m.pose.orientation.w = 1.0;
    out.markers.push_back(m);
  }
  const std::size_t nb = model.bodies.size();
  std::vector<Marker> springs, surface, nodes, pinned, grabbed;
  for (std::size_t b = 0; b < nb; ++b) {
    const std::string& name = model.bodies[b].name;
    const double d = node_diameter_m_[b];
    springs.push_back(make_marker(frame_id, stamp, name + "/springs", Marker::LINE_LIST, 0.2 * d,
                                  rgba(1.0f, 1.0f, 1.0f)));
    // Opaque on purpose: rviz's Interact tool cannot pick the interaction layer's faint click
    // spheres in front of a transparent shape (interaction.cpp).
    surface.push_back(make_marker(frame_id, stamp, name + "/surface", Marker::TRIANGLE_LIST, 1.0,
                                  rgba(0.35f, 0.65f, 1.0f, 1.0f)));
    nodes.push_back(make_marker(frame_id, stamp, name + "/nodes", Marker::SPHERE_LIST, d,
                                rgba(0.85f, 0.85f, 0.85f)));
    pinned.push_back(make_marker(frame_id, stamp, name + "/pinned", Marker::SPHERE_LIST, 1.8 * d,
                                 rgba(1.0f, 0.45f, 0.0f)));
    grabbed.push_back(make_marker(frame_id, stamp, name + "/grabbed", Marker::SPHERE_LIST,
                                  2.2 * d, rgba(1.0f, 1.0f, 0.0f)));
  }

  const Springs& active = world.active_springs();
  for (int k = 0; k < active.size(); ++k) {
    const auto ks = static_cast<std::size_t>(k);
    const int i = active.i[ks];
    const int j = active.j[ks];
    const Eigen::Vector3d xi = s.x.col(i);
    const Eigen::Vector3d xj = s.x.col(j);
    if (!xi.allFinite() || !xj.allFinite()) continue;
    const double l0 = active.rest_length[ks];
    const double strain = l0 > 0.0 ? (xi - xj).norm() / l0 - 1.0 : 0.0;
    Marker& m = springs[static_cast<std::size_t>(node_body_[static_cast<std::size_t>(i)])];
    const std_msgs::ColorRGBA c = strain_color(strain, style_.strain_color_scale);
    m.points.push_back(to_point(xi));
    m.points.push_back(to_point(xj));
    m.colors.push_back(c);
    m.colors.push_back(c);
  }

  for (int t : world.live_triangles()) {
    const auto& tri = model.triangles[static_cast<std::size_t>(t)];
    const Eigen::Vector3d a = s.x.col(tri[0]), b = s.x.col(tri[1]), c = s.x.col(tri[2]);
    if (!a.allFinite() || !b.allFinite() || !c.allFinite()) continue;
    Marker& m = surface[static_cast<std::size_t>(node_body_[static_cast<std::size_t>(tri[0])])];
    m.points.push_back(to_point(a));
    m.points.push_back(to_point(b));
    m.points.push_back(to_point(c));
    // Per-vertex colours switch rviz's lighting off for the list: without normals a lit
    // triangle list is black from one side.
    m.colors.insert(m.colors.end(), 3, m.color);
  }

  for (int n = 0; n < model.node_count(); ++n) {
    const auto k = static_cast<std::size_t>(n);
    if (!s.alive[k]) continue;
    const Eigen::Vector3d x = s.x.col(n);
    if (!x.allFinite()) continue;
    const auto b = static_cast<std::size_t>(node_body_[k]);
    const geometry_msgs::Point p = to_point(x);
    nodes[b].points.push_back(p);
    if (s.pinned[k]) pinned[b].points.push_back(p);
    if (s.grabbed[k]) grabbed[b].points.push_back(p);
  }

  for (std::size_t b = 0; b < nb; ++b) {
    finish(springs[b], out);
    finish(surface[b], out);
    finish(nodes[b], out);
    finish(pinned[b], out);
    finish(grabbed[b], out);
  }
}

}  // namespace ros_layer
}  // namespace mass_spring_sim
