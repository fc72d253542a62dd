// ROS layer without a master: markers built from a small inline scene, parameter validation,
// the geometry of a drag (drag_geometry.h).
#include <gtest/gtest.h>

#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include "mass_spring_sim/core/scene.h"
#include "mass_spring_sim/core/world.h"
#include "drag_geometry.h"
#include "file_access.h"
#include "latency.h"
#include "markers.h"
#include "params.h"

namespace mss = mass_spring_sim;
namespace rl = mass_spring_sim::ros_layer;
using visualization_msgs::Marker;

namespace {

// A 3 x 3 cloth pinned at node 0 and a 4-node rope (no surface).
const char* kScene = R"(
frame_id: lab
bodies:
  - name: sheet
    type: cloth
    rows: 3
    cols: 3
    size: [0.2, 0.2]
    mass: 0.09
    stiffness: 100
    pinned: [0]
  - name: string
    type: rope
    nodes: 4
    start: [0, 0, 1]
    end: [0.3, 0, 1]
    mass: 0.04
    stiffness: 100
)";

std::map<std::string, Marker> by_ns(const visualization_msgs::MarkerArray& a) {
  std::map<std::string, Marker> out;
  for (const Marker& m : a.markers) out[m.ns] = m;
  return out;
}

mss::World make_world() { return mss::World(mss::build_model(mss::parse_scene(kScene, "inline"))); }

}  // namespace

TEST(Markers, CountsMatchLiveNodesAndSprings) {
  mss::World world = make_world();
  rl::MarkerBuilder builder(world.model(), rl::MarkerStyle{});
  visualization_msgs::MarkerArray a;
  builder.build(world, "lab", ros::Time(0), false, a);
  auto m = by_ns(a);
  ASSERT_EQ(m.size(), 10u);  // 5 namespaces per body
  const auto& sheet = world.model().bodies[0];
  const auto& string = world.model().bodies[1];
  EXPECT_EQ(m["sheet/nodes"].points.size(), 9u);
  EXPECT_EQ(m["sheet/pinned"].points.size(), 1u);
  EXPECT_EQ(m["sheet/pinned"].action, Marker::ADD);
  EXPECT_EQ(m["sheet/grabbed"].action, Marker::DELETE);
  EXPECT_EQ(m["sheet/springs"].points.size(), 2u * static_cast<unsigned>(sheet.spring_count));
  EXPECT_EQ(m["sheet/surface"].points.size(), 3u * static_cast<unsigned>(sheet.triangle_count));
  // Per-vertex colours (rviz then draws the list unlit, the same from both sides), opaque.
  EXPECT_EQ(m["sheet/surface"].colors.size(), m["sheet/surface"].points.size());
  EXPECT_FLOAT_EQ(m["sheet/surface"].color.a, 1.0f);
  EXPECT_EQ(m["string/nodes"].points.size(), 4u);
  EXPECT_EQ(m["string/springs"].points.size(), 2u * static_cast<unsigned>(string.spring_count));
  EXPECT_EQ(m["string/surface"].action, Marker::DELETE);  // a rope has no surface
  EXPECT_EQ(m["string/pinned"].action, Marker::DELETE);
  for (const auto& kv : m) {
    EXPECT_EQ(kv.second.header.frame_id, "lab");
    EXPECT_EQ(kv.second.id, 0);
    for (const auto& p : kv.second.points)
      EXPECT_TRUE(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z));
  }
}

TEST(Markers, DeleteAllFirstOnlyWhenAsked) {
  mss::World world = make_world();
  rl::MarkerBuilder builder(world.model(), rl::MarkerStyle{});
  visualization_msgs::MarkerArray a;
  builder.build(world, "lab", ros::Time(0), true, a);
  ASSERT_FALSE(a.markers.empty());
  EXPECT_EQ(a.markers.front().action, Marker::DELETEALL);
  builder.build(world, "lab", ros::Time(0), false, a);
  for (const Marker& m : a.markers) EXPECT_NE(m.action, Marker::DELETEALL);
}

TEST(Markers, CutRemovesTouchingSpringsAndGrabIsHighlighted) {
  mss::World world = make_world();
  rl::MarkerBuilder builder(world.model(), rl::MarkerStyle{});
  visualization_msgs::MarkerArray a;
  builder.build(world, "lab", ros::Time(0), false, a);
  const std::size_t lines = by_ns(a)["sheet/springs"].points.size();
  int removed = 0;
  ASSERT_TRUE(world.cut("sheet", {4}, &removed).ok);  // the centre node
  ASSERT_TRUE(world.grab("sheet", 8, Eigen::Vector3d(0.3, 0.3, 0.1)).ok);
  builder.build(world, "lab", ros::Time(0), false, a);
  auto m = by_ns(a);
  EXPECT_EQ(m["sheet/springs"].points.size(), lines - 2u * static_cast<unsigned>(removed));
  EXPECT_EQ(m["sheet/nodes"].points.size(), 8u);
  EXPECT_EQ(m["sheet/grabbed"].action, Marker::ADD);
  EXPECT_EQ(m["sheet/grabbed"].points.size(), 1u);
}

// The output thread builds into the same array at 30 Hz: a second build of the same scene must
// reuse the point lists (no reallocation) and give the same markers as a fresh array; a
// captured input must give what the World gives.
TEST(Markers, RebuildReusesTheListsAndMatchesAFreshBuild) {
  mss::World world = make_world();
  rl::MarkerBuilder builder(world.model(), rl::MarkerStyle{});
  visualization_msgs::MarkerArray reused;
  builder.build(world, "lab", ros::Time(1), true, reused);  // DELETEALL first, then not
  builder.build(world, "lab", ros::Time(1), false, reused);
  ASSERT_EQ(reused.markers.size(), 10u);
  const geometry_msgs::Point* springs = reused.markers[0].points.data();
  const geometry_msgs::Point* surface = reused.markers[1].points.data();
  ASSERT_EQ(reused.markers[0].ns, "sheet/springs");
  ASSERT_GT(reused.markers[0].points.size(), 0u);
  const double z0 = world.state().x(2, 8);
  ASSERT_EQ(world.step_n(5), 5);
  rl::MarkerInput in;
  rl::capture(world, in);
  builder.build(in, "lab", ros::Time(2), false, reused);
  EXPECT_EQ(reused.markers[0].points.data(), springs);
  EXPECT_EQ(reused.markers[1].points.data(), surface);
  visualization_msgs::MarkerArray fresh;
  builder.build(world, "lab", ros::Time(2), false, fresh);
  ASSERT_EQ(fresh.markers.size(), reused.markers.size());
  for (std::size_t k = 0; k < fresh.markers.size(); ++k) {
    const Marker& a = fresh.markers[k];
    const Marker& b = reused.markers[k];
    EXPECT_EQ(a.ns, b.ns);
    EXPECT_EQ(a.type, b.type);
    EXPECT_EQ(a.action, b.action);
    EXPECT_EQ(a.header.stamp, b.header.stamp);
    EXPECT_DOUBLE_EQ(a.scale.x, b.scale.x);
    ASSERT_EQ(a.points.size(), b.points.size()) << a.ns;
    ASSERT_EQ(a.colors.size(), b.colors.size()) << a.ns;
    for (std::size_t p = 0; p < a.points.size(); ++p) {
      EXPECT_EQ(a.points[p].x, b.points[p].x);
      EXPECT_EQ(a.points[p].z, b.points[p].z);
    }
    for (std::size_t c = 0; c < a.colors.size(); ++c) EXPECT_EQ(a.colors[c].g, b.colors[c].g);
  }
  // The rebuilt nodes are the World's now, and they moved.
  ASSERT_EQ(reused.markers[2].ns, "sheet/nodes");
  EXPECT_EQ(reused.markers[2].points[8].z, world.state().x(2, 8));
  EXPECT_NE(world.state().x(2, 8), z0);
}

// ~marker_springs / ~marker_nodes false: those lists go out empty as DELETE (rviz removes them),
// the capture copies no springs, and the surface, pinned and grabbed lists are unchanged.
TEST(Markers, SpringAndNodeListsCanBeLeftOut) {
  mss::World world = make_world();
  ASSERT_TRUE(world.grab("sheet", 8, Eigen::Vector3d(0.3, 0.3, 0.1)).ok);
  rl::MarkerBuilder full(world.model(), rl::MarkerStyle{});
  rl::MarkerStyle light_style;
  light_style.springs = false;
  light_style.nodes = false;
  rl::MarkerBuilder light(world.model(), light_style);
  visualization_msgs::MarkerArray a, b;
  full.build(world, "lab", ros::Time(0), false, a);
  light.build(world, "lab", ros::Time(0), false, b);
  auto mf = by_ns(a);
  auto ml = by_ns(b);
  ASSERT_EQ(ml.size(), 10u);
  for (const char* ns : {"sheet/springs", "string/springs", "sheet/nodes", "string/nodes"}) {
    EXPECT_EQ(ml[ns].action, Marker::DELETE) << ns;
    EXPECT_TRUE(ml[ns].points.empty()) << ns;
    EXPECT_TRUE(ml[ns].colors.empty()) << ns;
    EXPECT_EQ(mf[ns].action, Marker::ADD) << ns;
  }
  for (const char* ns : {"sheet/surface", "sheet/pinned", "sheet/grabbed"}) {
    EXPECT_EQ(ml[ns].action, Marker::ADD) << ns;
    EXPECT_EQ(ml[ns].points.size(), mf[ns].points.size()) << ns;
  }
  EXPECT_EQ(ml["sheet/pinned"].points.size(), 1u);
  EXPECT_EQ(ml["sheet/grabbed"].points.size(), 1u);
  rl::MarkerInput in;
  rl::capture(world, in, light_style);
  EXPECT_TRUE(in.spring_i.empty() && in.spring_j.empty() && in.rest_length_m.empty());
  rl::capture(world, in);
  EXPECT_EQ(in.spring_i.size(), static_cast<std::size_t>(world.active_springs().size()));
}

TEST(Markers, ContactsListOnlyWhenAsked) {
  // A rope 1 cm below a table, its last node pinned: after a step its four free nodes lie on
  // the table, in contact (World::contact_nodes).
  mss::World world(mss::build_model(mss::parse_scene(R"(
obstacles:
  - {name: table, type: plane, point: [0, 0, 0], normal: [0, 0, 1]}
bodies:
  - {name: r, type: rope, nodes: 5, start: [0, 0, -0.01], end: [0.4, 0, -0.01], node_mass: 0.1,
     stiffness: 100, pinned: [4]})", "inline")));
  ASSERT_TRUE(world.step());
  ASSERT_EQ(world.contact_nodes().size(), 4u);
  rl::MarkerStyle with;
  with.contacts = true;
  visualization_msgs::MarkerArray a, b;
  rl::MarkerBuilder(world.model(), rl::MarkerStyle{}).build(world, "lab", ros::Time(0), false, a);
  rl::MarkerBuilder(world.model(), with).build(world, "lab", ros::Time(0), false, b);
  EXPECT_EQ(by_ns(a).count("contacts"), 0u);  // not asked: not sent at all
  ASSERT_EQ(b.markers.size(), a.markers.size() + 1);
  const Marker& m = b.markers.back();
  EXPECT_EQ(m.ns, "contacts");
  EXPECT_EQ(m.type, Marker::SPHERE_LIST);
  EXPECT_EQ(m.action, Marker::ADD);
  ASSERT_EQ(m.points.size(), 4u);
  for (std::size_t k = 0; k < 4; ++k) {
    EXPECT_DOUBLE_EQ(m.points[k].x, world.state().x(0, static_cast<int>(k)));
    EXPECT_NEAR(m.points[k].z, 0.0, 1e-12);
  }
  // Lifted off the table (every node put 0.5 m up, at rest): the list empties, sent as DELETE.
  mss::WorldState lifted = world.world_state();
  lifted.state.x.row(2).array() += 0.5;
  lifted.state.x_prev = lifted.state.x;
  lifted.state.target = lifted.state.x;
  ASSERT_TRUE(world.set_state(lifted).ok);
  ASSERT_TRUE(world.step());
  rl::MarkerBuilder(world.model(), with).build(world, "lab", ros::Time(0), false, b);
  EXPECT_EQ(by_ns(b)["contacts"].action, Marker::DELETE);
  EXPECT_TRUE(by_ns(b)["contacts"].points.empty());
}

TEST(Markers, StrainColours) {
  mss::World world = make_world();
  rl::MarkerBuilder builder(world.model(), rl::MarkerStyle{});
  // Pull the rope's end far out: its last spring is stretched, drawn red (no blue, no green).
  ASSERT_TRUE(world.grab("string", 3, Eigen::Vector3d(1.0, 0.0, 1.0)).ok);
  world.step();
  visualization_msgs::MarkerArray a;
  builder.build(world, "lab", ros::Time(0), false, a);
  const Marker springs = by_ns(a)["string/springs"];
  ASSERT_FALSE(springs.colors.empty());
  ASSERT_EQ(springs.colors.size(), springs.points.size());
  const auto& c = springs.colors.back();
  EXPECT_FLOAT_EQ(c.r, 1.0f);
  EXPECT_LT(c.g, 0.01f);
  EXPECT_LT(c.b, 0.01f);
}

TEST(Params, DefaultsAreValid) { EXPECT_TRUE(rl::NodeParams().validate().ok); }

TEST(Params, ErrorsNameTheKeyAndValue) {
  rl::NodeParams p;
  p.outer_step_s = -1.0;
  mss::Status st = p.validate();
  EXPECT_FALSE(st.ok);
  EXPECT_NE(st.message.find("~outer_step"), std::string::npos);
  EXPECT_NE(st.message.find("-1"), std::string::npos);
  p = rl::NodeParams();
  p.clock_start_s = 0.5;
  EXPECT_FALSE(p.validate().ok);
  p = rl::NodeParams();
  p.real_time_factor = std::nan("");
  EXPECT_FALSE(p.validate().ok);
  p = rl::NodeParams();
  p.state_rate_hz = -3.0;
  EXPECT_FALSE(p.validate().ok);
}

TEST(Params, ReactionRateIsZeroOrPositive) {
  rl::NodeParams p;
  EXPECT_EQ(p.reaction_rate_hz, 0.0);  // with ~state
  p.reaction_rate_hz = 1000.0;
  EXPECT_TRUE(p.validate().ok);
  p.reaction_rate_hz = -5.0;
  const mss::Status st = p.validate();
  EXPECT_FALSE(st.ok);
  EXPECT_NE(st.message.find("~reaction_rate"), std::string::npos) << st.message;
  EXPECT_NE(st.message.find("-5"), std::string::npos) << st.message;
  p.reaction_rate_hz = std::nan("");
  EXPECT_FALSE(p.validate().ok);
}

// Unset, the springs and the nodes are drawn up to ~marker_detail_nodes nodes and left out above
// (the surface, pinned and grabbed lists stay); set, each is as asked whatever the size.
TEST(Params, MarkerDetailFollowsTheNodeCountUnlessSet) {
  rl::NodeParams p;
  EXPECT_EQ(p.marker_detail_nodes, 5000);
  rl::MarkerDetail d = rl::marker_detail(p, 5000);
  EXPECT_TRUE(d.springs && d.nodes);
  EXPECT_EQ(d.why, "springs and nodes (5000 <= ~marker_detail_nodes 5000)");
  d = rl::marker_detail(p, 16384);
  EXPECT_FALSE(d.springs || d.nodes);
  EXPECT_EQ(d.why, "surface, pinned and grabbed nodes only (16384 > ~marker_detail_nodes 5000)");
  p.marker_springs_set = true;  // _marker_springs:=true on the 128^2 cloth
  p.marker_springs = true;
  d = rl::marker_detail(p, 16384);
  EXPECT_TRUE(d.springs);
  EXPECT_FALSE(d.nodes);
  p.marker_nodes_set = true;
  p.marker_nodes = false;
  d = rl::marker_detail(p, 100);
  EXPECT_TRUE(d.springs);
  EXPECT_FALSE(d.nodes);
  EXPECT_EQ(d.why, "springs, no nodes");
  p = rl::NodeParams();
  p.marker_detail_nodes = -1;
  const mss::Status st = p.validate();
  EXPECT_FALSE(st.ok);
  EXPECT_NE(st.message.find("~marker_detail_nodes"), std::string::npos) << st.message;
}

// Nearest rank: of 1, 2, ..., 200 ms the median is the 100th, p99 the 198th; once more samples
// than the window holds came, only the last kSamples count.
TEST(LatencyWindow, NearestRankPercentilesOfTheLastSamples) {
  rl::LatencyWindow w;
  EXPECT_EQ(w.percentile(0.99), 0.0);
  for (int i = 200; i >= 1; --i) w.add(1e-3 * i);
  EXPECT_EQ(w.count(), 200u);
  EXPECT_DOUBLE_EQ(w.percentile(0.5), 0.100);
  EXPECT_DOUBLE_EQ(w.percentile(0.99), 0.198);
  EXPECT_DOUBLE_EQ(w.percentile(1.0), 0.200);
  rl::LatencyWindow full;
  for (std::size_t i = 0; i < rl::LatencyWindow::kSamples; ++i) full.add(1.0);
  for (std::size_t i = 0; i < rl::LatencyWindow::kSamples; ++i) full.add(0.002);
  EXPECT_EQ(full.count(), rl::LatencyWindow::kSamples);
  EXPECT_DOUBLE_EQ(full.percentile(1.0), 0.002);
}

TEST(Params, DragModeIsPaperOrOffset) {
  rl::NodeParams p;
  EXPECT_EQ(p.drag_mode, "offset");
  p.drag_mode = "paper";
  EXPECT_TRUE(p.validate().ok);
  p.drag_mode = "Paper";
  mss::Status st = p.validate();
  EXPECT_FALSE(st.ok);
  EXPECT_NE(st.message.find("~drag_mode"), std::string::npos) << st.message;
  EXPECT_NE(st.message.find("'Paper'"), std::string::npos) << st.message;
  p.drag_mode = "paper";
  p.camera_frame = "";
  st = p.validate();
  EXPECT_FALSE(st.ok);
  EXPECT_NE(st.message.find("~camera_frame"), std::string::npos) << st.message;
  p.camera_frame = "/rviz_camera";
  EXPECT_FALSE(p.validate().ok);
  p.drag_mode = "offset";  // the camera frame is not used
  EXPECT_TRUE(p.validate().ok);
}

// A camera at (0, -4, 1) looking along +y through the pointer's point (0.3, 0, 1.1).
TEST(DragGeometry, DistanceToTheRay) {
  const Eigen::Vector3d eye(0.0, -4.0, 1.0), through(0.3, 0.0, 1.1);
  EXPECT_NEAR(rl::distance_to_ray(eye, through, through), 0.0, 1e-12);
  EXPECT_NEAR(rl::distance_to_ray(eye, through, eye + 2.0 * (through - eye)), 0.0, 1e-12);
  // Behind the eye: the distance to the eye.
  EXPECT_DOUBLE_EQ(rl::distance_to_ray(eye, through, Eigen::Vector3d(0.0, -7.0, 1.0)), 3.0);
  // Axis-aligned ray: the distance across it.
  const Eigen::Vector3d e2(0.0, -4.0, 0.0), t2(0.0, 0.0, 0.0);
  EXPECT_DOUBLE_EQ(rl::distance_to_ray(e2, t2, Eigen::Vector3d(0.3, 1.0, 0.4)), 0.5);
  EXPECT_DOUBLE_EQ(rl::distance_to_ray(t2, t2, Eigen::Vector3d(0.3, 0.0, 0.4)), 0.5);
}

TEST(DragGeometry, NearestToTheRayNotToTheHitPoint) {
  // The pointer's 3-D point is on the front of a body; the ray from the eye through it passes
  // exactly through node 2, far behind; node 0 is nearest the hit point itself.
  const Eigen::Vector3d eye(0.0, -4.0, 0.0), hit(0.1, -1.0, 0.0);
  const Eigen::Vector3d dir = (hit - eye).normalized();
  const std::vector<Eigen::Vector3d> nodes = {
      hit + Eigen::Vector3d(0.0, 0.0, 0.05),  // 0: 5 cm from the hit point, off the ray
      eye + 4.0 * dir + Eigen::Vector3d(0.0, 0.0, 0.02),  // 1: 2 cm off the ray
      eye + 5.0 * dir,                                    // 2: on the ray, 2 m behind the hit
      Eigen::Vector3d(0.0, -5.0, 0.0)};                   // 3: behind the eye
  EXPECT_EQ(rl::nearest_to_ray(nodes, eye, hit), 2);
  // Offset mode's criterion picks node 0 on the same click.
  int nearest_hit = 0;
  for (int k = 1; k < 4; ++k)
    if ((nodes[static_cast<std::size_t>(k)] - hit).norm() <
        (nodes[static_cast<std::size_t>(nearest_hit)] - hit).norm())
      nearest_hit = k;
  EXPECT_EQ(nearest_hit, 0);
  // Two nodes on the ray: the one in front (nearer the eye) wins, whatever their order.
  const std::vector<Eigen::Vector3d> stacked = {eye + 6.0 * dir, eye + 3.0 * dir,
                                                eye + 9.0 * dir};
  EXPECT_EQ(rl::nearest_to_ray(stacked, eye, hit), 1);
  EXPECT_EQ(rl::nearest_to_ray({}, eye, hit), -1);
  // Non-finite positions are never picked.
  const double inf = std::numeric_limits<double>::infinity();
  const std::vector<Eigen::Vector3d> one_finite = {Eigen::Vector3d(inf, 0, 0),
                                                   Eigen::Vector3d(1, 0, 0)};
  EXPECT_EQ(rl::nearest_to_ray(one_finite, eye, hit), 1);
}

TEST(DragGeometry, PaperSnapsTheNodeToThePointerOffsetKeepsItsOffset) {
  const Eigen::Vector3d node(0.95, -0.02, 0.05), pointer(1.0, 0.01, 0.07);
  const Eigen::Vector3d pose_start(0.0, 0.0, 0.0), pose_now(0.25, -0.5, 0.125);
  rl::DragMode mode;
  ASSERT_TRUE(rl::parse_drag_mode("paper", &mode));
  EXPECT_EQ(mode, rl::DragMode::kPaper);
  const Eigen::Vector3d anchor = rl::drag_anchor(mode, node, pointer);
  EXPECT_EQ(anchor, pointer);  // at MOUSE_DOWN the node goes to the pointer, exactly
  EXPECT_EQ(rl::drag_target(anchor, pose_start, pose_start), pointer);
  // rviz moves the marker by (pose_now - pose_start) and the pointer's point with it.
  EXPECT_EQ(rl::drag_target(anchor, pose_start, pose_now), Eigen::Vector3d(pointer + pose_now));
  ASSERT_TRUE(rl::parse_drag_mode("offset", &mode));
  EXPECT_EQ(rl::drag_anchor(mode, node, pointer), node);
  EXPECT_EQ(rl::drag_target(rl::drag_anchor(mode, node, pointer), pose_start, pose_now),
            Eigen::Vector3d(node + pose_now));
  EXPECT_FALSE(rl::parse_drag_mode("screen", &mode));
}

TEST(Params, ResolvePath) {
  EXPECT_EQ(rl::resolve_path("/a/b.yaml"), "/a/b.yaml");
  EXPECT_EQ(rl::resolve_path("rel/b.yaml"), "rel/b.yaml");
  EXPECT_EQ(rl::resolve_path("package://surely_no_such_package_xyz/b.yaml"), "");
}

TEST(Params, SceneLimitsAreValidated) {
  rl::NodeParams p;
  p.max_nodes = 0;
  EXPECT_EQ(p.validate().message, "~max_nodes: must be >= 1, got 0");
  p = rl::NodeParams();
  p.max_springs = -1;
  EXPECT_EQ(p.validate().message, "~max_springs: must be >= 0, got -1");
  p = rl::NodeParams();
  p.max_scene_bytes = 0;
  EXPECT_EQ(p.validate().message, "~max_scene_bytes: must be >= 1 byte, got 0");
  p = rl::NodeParams();
  p.scene_dirs_malformed = true;
  EXPECT_EQ(p.validate().message,
            "~scene_dirs: must be a directory name or a list of them (strings)");
}

// --- AllowedDirectories (file_access.h): a scratch tree of real files, links and a FIFO ----------

namespace fs = std::filesystem;

class FileAccess : public testing::Test {
 protected:
  // root/allowed/{scene.yaml, big.yaml, sub/, link_out.yaml -> ../outside/secret.yaml,
  //               link_in.yaml -> scene.yaml, fifo}, root/allowed2/x.yaml, root/outside/secret.yaml
  void SetUp() override {
    std::string tmpl = (fs::temp_directory_path() / "mss_file_access_XXXXXX").string();
    ASSERT_NE(mkdtemp(tmpl.data()), nullptr);
    root_ = fs::canonical(tmpl);
    allowed_ = root_ / "allowed";
    fs::create_directories(allowed_ / "sub");
    fs::create_directories(root_ / "allowed2");
    fs::create_directories(root_ / "outside");
    write(allowed_ / "scene.yaml", "bodies: []\n");
    write(allowed_ / "big.yaml", std::string(1000, '#'));
    write(root_ / "allowed2" / "x.yaml", "x\n");
    write(root_ / "outside" / "secret.yaml", "secret\n");
    fs::create_symlink("../outside/secret.yaml", allowed_ / "link_out.yaml");
    fs::create_symlink("scene.yaml", allowed_ / "link_in.yaml");
    ASSERT_EQ(mkfifo((allowed_ / "fifo").c_str(), 0600), 0);
    ASSERT_TRUE(dirs_.add(allowed_.string(), "~scene_dirs[0]").ok);
  }
  void TearDown() override { fs::remove_all(root_); }

  static void write(const fs::path& p, const std::string& text) { std::ofstream(p) << text; }
  mss::Status read(const std::string& path, std::string* canonical = nullptr) const {
    std::string c;
    mss::Status st = dirs_.check_read(path, 500, "~max_scene_bytes", &c);
    if (canonical) *canonical = c;
    return st;
  }
  std::string outside_message(const std::string& path, const fs::path& resolved) const {
    return "path: '" + path + "' resolves to '" + resolved.string() +
           "', outside the allowed directories [" + allowed_.string() + "] (~scene_dirs)";
  }

  fs::path root_, allowed_;
  rl::AllowedDirectories dirs_{"~scene_dirs"};
};

TEST_F(FileAccess, ReadsAFileInsideAndGivesItsCanonicalPath) {
  std::string c;
  const std::string path = (allowed_ / "sub" / ".." / "scene.yaml").string();
  ASSERT_TRUE(read(path, &c).ok) << read(path).message;
  EXPECT_EQ(c, (allowed_ / "scene.yaml").string());
  // A link to a file inside stays inside; the canonical path is the link's target.
  ASSERT_TRUE(read((allowed_ / "link_in.yaml").string(), &c).ok);
  EXPECT_EQ(c, (allowed_ / "scene.yaml").string());
  EXPECT_EQ(dirs_.describe(), "[" + allowed_.string() + "]");
}

TEST_F(FileAccess, DotDotCannotEscape) {
  const std::string path = (allowed_ / "sub" / ".." / ".." / "outside" / "secret.yaml").string();
  EXPECT_EQ(read(path).message, outside_message(path, root_ / "outside" / "secret.yaml"));
}

TEST_F(FileAccess, SymlinkCannotEscape) {
  const std::string path = (allowed_ / "link_out.yaml").string();
  EXPECT_EQ(read(path).message, outside_message(path, root_ / "outside" / "secret.yaml"));
}

TEST_F(FileAccess, ASiblingWithTheSamePrefixIsOutside) {
  const std::string path = (root_ / "allowed2" / "x.yaml").string();
  EXPECT_EQ(read(path).message, outside_message(path, root_ / "allowed2" / "x.yaml"));
}

TEST_F(FileAccess, RelativePathsAreTakenFromTheWorkingDirectory) {
  const fs::path cwd = fs::current_path();
  fs::current_path(allowed_ / "sub");
  std::string c;
  const mss::Status inside = read("../scene.yaml", &c);
  const mss::Status outside = read("../../outside/secret.yaml");
  fs::current_path(cwd);
  EXPECT_TRUE(inside.ok) << inside.message;
  EXPECT_EQ(c, (allowed_ / "scene.yaml").string());
  EXPECT_EQ(outside.message,
            outside_message("../../outside/secret.yaml", root_ / "outside" / "secret.yaml"));
}

TEST_F(FileAccess, MissingSpecialTooLargeAndMalformedAreRefused) {
  const std::string missing = (allowed_ / "none.yaml").string();
  EXPECT_EQ(read(missing).message, "path: '" + missing + "': no such file");
  // Outside, a missing file is refused as outside: nothing is said about what exists there.
  const std::string missing_out = (root_ / "outside" / "none.yaml").string();
  EXPECT_EQ(read(missing_out).message,
            outside_message(missing_out, root_ / "outside" / "none.yaml"));
  const std::string fifo = (allowed_ / "fifo").string();
  EXPECT_EQ(read(fifo).message, "path: '" + fifo + "': not a regular file");
  const std::string dir = (allowed_ / "sub").string();
  EXPECT_EQ(read(dir).message, "path: '" + dir + "': not a regular file");
  const std::string big = (allowed_ / "big.yaml").string();
  EXPECT_EQ(read(big).message,
            "path: '" + big + "': 1000 bytes, limit 500 bytes (~max_scene_bytes)");
  EXPECT_EQ(read("").message, "path: empty");
  EXPECT_EQ(read(allowed_.string() + "/scene.yaml" + '\0' + "/../../x").message,
            "path: contains a NUL character");
}

TEST_F(FileAccess, AddRefusesWhatIsNotADirectory) {
  rl::AllowedDirectories d;
  const std::string missing = (root_ / "nope").string();
  EXPECT_EQ(d.add(missing, "~scene_dirs[1]").message,
            "~scene_dirs[1]: '" + missing + "': No such file or directory");
  const std::string file = (allowed_ / "scene.yaml").string();
  EXPECT_EQ(d.add(file, "~scene_dirs[2]").message,
            "~scene_dirs[2]: '" + file + "' is not a directory");
  EXPECT_EQ(d.add("", "~scene_dirs[3]").message, "~scene_dirs[3]: empty directory name");
  // With no directory at all, everything is outside.
  std::string c;
  EXPECT_FALSE(d.check_read(file, 1000, "~max_scene_bytes", &c).ok);
  EXPECT_EQ(d.describe(), "[]");
}

TEST_F(FileAccess, WriteChecks) {
  std::string c;
  const std::string fresh = (allowed_ / "sub" / "state.bin").string();
  ASSERT_TRUE(dirs_.check_write(fresh, &c).ok);
  EXPECT_EQ(c, fresh);
  const std::string nodir = (allowed_ / "nodir" / "state.bin").string();
  EXPECT_EQ(dirs_.check_write(nodir, &c).message,
            "path: '" + nodir + "': no such directory '" + (allowed_ / "nodir").string() + "'");
  const std::string link = (allowed_ / "link_out.yaml").string();
  EXPECT_EQ(dirs_.check_write(link, &c).message,
            outside_message(link, root_ / "outside" / "secret.yaml"));
  const std::string fifo = (allowed_ / "fifo").string();
  EXPECT_EQ(dirs_.check_write(fifo, &c).message,
            "path: '" + fifo + "': exists and is not a regular file");
}

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
