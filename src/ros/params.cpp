#include "params.h"

#include <ros/package.h>

#include <cmath>
#include <sstream>

#include "drag_geometry.h"

namespace mass_spring_sim {
namespace ros_layer {

namespace {

std::string describe(const std::string& key, double value, const std::string& must) {
  std::ostringstream out;
  out << "~" << key << ": must be " << must << ", got " << value;
  return out.str();
}

}  // namespace

Status NodeParams::validate() const {
  if (!std::isfinite(markers_rate_hz) || markers_rate_hz < 0.0)
    return Status::error(describe("markers_rate", markers_rate_hz, ">= 0 Hz"));
  if (!std::isfinite(state_rate_hz) || state_rate_hz < 0.0)
    return Status::error(describe("state_rate", state_rate_hz, ">= 0 Hz"));
  if (!std::isfinite(reaction_rate_hz) || reaction_rate_hz < 0.0)
    return Status::error(describe("reaction_rate", reaction_rate_hz, ">= 0 Hz (0: with ~state)"));
  if (!std::isfinite(outer_step_s) || outer_step_s <= 0.0 || outer_step_s > 0.1)
    return Status::error(describe("outer_step", outer_step_s, "in (0, 0.1] s"));
  if (!std::isfinite(real_time_factor) || real_time_factor < 0.0)
    return Status::error(
        describe("real_time_factor", real_time_factor, ">= 0 (0: as fast as possible)"));
  if (!std::isfinite(clock_start_s) || clock_start_s <= 1.0)
    return Status::error(describe("clock_start", clock_start_s,
                                  "> 1 s (interactive markers drop feedback before 1 s)"));
  if (!std::isfinite(interaction_rate_hz) || interaction_rate_hz < 0.0)
    return Status::error(describe("interaction_rate", interaction_rate_hz, ">= 0 Hz"));
  if (marker_detail_nodes < 0)
    return Status::error(describe("marker_detail_nodes", marker_detail_nodes, ">= 0 nodes"));
  if (max_pin_handles < 0)
    return Status::error(describe("max_pin_handles", max_pin_handles, ">= 0"));
  if (!std::isfinite(strain_color_scale) || strain_color_scale <= 0.0)
    return Status::error(describe("strain_color_scale", strain_color_scale, "> 0"));
  DragMode mode = DragMode::kOffset;
  if (!parse_drag_mode(drag_mode, &mode))
    return Status::error("~drag_mode: must be paper or offset, got '" + drag_mode + "'");
  if (mode == DragMode::kPaper && (camera_frame.empty() || camera_frame[0] == '/'))
    return Status::error("~camera_frame: must be a tf frame name (not empty, no leading '/') "
                         "with ~drag_mode paper, got '" + camera_frame + "'");
  if (scene_dirs_malformed)
    return Status::error("~scene_dirs: must be a directory name or a list of them (strings)");
  if (max_nodes < 1) return Status::error(describe("max_nodes", max_nodes, ">= 1"));
  if (max_springs < 0) return Status::error(describe("max_springs", max_springs, ">= 0"));
  if (max_scene_bytes < 1)
    return Status::error(describe("max_scene_bytes", max_scene_bytes, ">= 1 byte"));
  return Status::success();
}

MarkerDetail marker_detail(const NodeParams& p, int nodes) {
  MarkerDetail d;
  const bool detailed = nodes <= p.marker_detail_nodes;
  d.springs = p.marker_springs_set ? p.marker_springs : detailed;
  d.nodes = p.marker_nodes_set ? p.marker_nodes : detailed;
  std::ostringstream why;
  why << (d.springs && d.nodes ? "springs and nodes"
          : d.springs          ? "springs, no nodes"
          : d.nodes            ? "nodes, no springs"
                               : "surface, pinned and grabbed nodes only");
  if (!p.marker_springs_set || !p.marker_nodes_set) {
    why << " (" << nodes << (detailed ? " <= " : " > ") << "~marker_detail_nodes "
        << p.marker_detail_nodes << ")";
  }
  d.why = why.str();
  return d;
}

NodeParams read_params(const ros::NodeHandle& pnh) {
  NodeParams p;
  pnh.param("scene", p.scene_path, p.scene_path);
  pnh.param("frame_id", p.frame_id, p.frame_id);
  pnh.param("replay", p.replay_bag, p.replay_bag);
  pnh.param("state_dir", p.state_dir, p.state_dir);
  pnh.param("isa", p.isa, p.isa);
  pnh.param("markers_rate", p.markers_rate_hz, p.markers_rate_hz);
  pnh.param("state_rate", p.state_rate_hz, p.state_rate_hz);
  pnh.param("reaction_rate", p.reaction_rate_hz, p.reaction_rate_hz);
  pnh.param("outer_step", p.outer_step_s, p.outer_step_s);
  pnh.param("real_time_factor", p.real_time_factor, p.real_time_factor);
  pnh.param("publish_clock", p.publish_clock, p.publish_clock);
  pnh.param("clock_start", p.clock_start_s, p.clock_start_s);
  pnh.param("interaction_rate", p.interaction_rate_hz, p.interaction_rate_hz);
  pnh.param("max_pin_handles", p.max_pin_handles, p.max_pin_handles);
  pnh.param("strain_color_scale", p.strain_color_scale, p.strain_color_scale);
  p.marker_springs_set = pnh.getParam("marker_springs", p.marker_springs);
  p.marker_nodes_set = pnh.getParam("marker_nodes", p.marker_nodes);
  pnh.param("marker_detail_nodes", p.marker_detail_nodes, p.marker_detail_nodes);
  pnh.param("marker_contacts", p.marker_contacts, p.marker_contacts);
  pnh.param("start_paused", p.start_paused, p.start_paused);
  pnh.param("drag_mode", p.drag_mode, p.drag_mode);
  pnh.param("camera_frame", p.camera_frame, p.camera_frame);
  if (pnh.hasParam("scene_dirs")) {
    // A list of directories, or one directory as a plain string (what `_scene_dirs:=DIR` on
    // the command line and <param> in a launch file give: roscpp does not parse lists there).
    p.scene_dirs_set = true;
    std::string one;
    if (pnh.getParam("scene_dirs", one)) {
      p.scene_dirs = {one};
    } else {
      p.scene_dirs_malformed = !pnh.getParam("scene_dirs", p.scene_dirs);
    }
  }
  pnh.param("max_nodes", p.max_nodes, p.max_nodes);
  pnh.param("max_springs", p.max_springs, p.max_springs);
  pnh.param("max_scene_bytes", p.max_scene_bytes, p.max_scene_bytes);
  return p;
}

std::string resolve_path(const std::string& path) {
  const std::string prefix = "package://";
  if (path.compare(0, prefix.size(), prefix) != 0) return path;
  const std::string rest = path.substr(prefix.size());
  const std::size_t slash = rest.find('/');
  const std::string package = rest.substr(0, slash);
  const std::string dir = ros::package::getPath(package);
  if (dir.empty()) return {};
  return slash == std::string::npos ? dir : dir + rest.substr(slash);
}

std::string default_scene_dir() {
  const std::string dir = ros::package::getPath("mass_spring_sim");
  return dir.empty() ? std::string("config") : dir + "/config";
}

std::string default_scene_path() { return default_scene_dir() + "/cloth.yaml"; }

}  // namespace ros_layer
}  // namespace mass_spring_sim
