// ROS layer without a master: markers built from a small inline scene, parameter validation.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <string>

#include "mass_spring_sim/core/scene.h"
#include "mass_spring_sim/core/world.h"
#include "mass_spring_sim/ros/markers.h"
#include "mass_spring_sim/ros/params.h"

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

TEST(Params, ResolvePath) {
  EXPECT_EQ(rl::resolve_path("/a/b.yaml"), "/a/b.yaml");
  EXPECT_EQ(rl::resolve_path("rel/b.yaml"), "rel/b.yaml");
  EXPECT_EQ(rl::resolve_path("package://surely_no_such_package_xyz/b.yaml"), "");
}

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
