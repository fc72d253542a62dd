// The YAML scene format: the shipped scenes load, and every broken scene gets an error that
// names the key, the value and the line.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

#include "test_util.h"

namespace mass_spring_sim {
namespace {

using test::scene_error;

TEST(ShippedScenes, ClothAndCubeLoad) {
  const Scene cloth = load_scene_file(test::source_path("config/cloth.yaml"));
  EXPECT_EQ(cloth.settings.frame_id, "world");
  EXPECT_TRUE(cloth.settings.time_step_auto);
  EXPECT_DOUBLE_EQ(cloth.settings.gravity_m_per_s2.z(), -9.81);
  const Model cm = build_model(cloth);
  EXPECT_EQ(cm.node_count(), 400);
  EXPECT_EQ(cm.spring_count(), 2 * 20 * 19 + 2 * 19 * 19);
  EXPECT_EQ(cm.initially_pinned[0] + cm.initially_pinned[19], 2);

  const Model cube = build_model(load_scene_file(test::source_path("config/cube.yaml")));
  EXPECT_EQ(cube.node_count(), 125);
  EXPECT_EQ(cube.spring_count(), 3 * 4 * 25 + 2 * 3 * 5 * 16 + 4 * 64);
}

TEST(SceneSettings, ReadOntoDefaults) {
  const Scene s = parse_scene(R"(
frame_id: map
gravity: [0, -1.62, 0]
environment_damping: 0.3
time_step: 0.0002
safety_factor: 0.5
bodies: [{name: r, type: rope, nodes: 2, node_mass: 1, stiffness: 1}])");
  EXPECT_EQ(s.settings.frame_id, "map");
  EXPECT_DOUBLE_EQ(s.settings.gravity_m_per_s2.y(), -1.62);
  EXPECT_DOUBLE_EQ(s.settings.environment_damping_per_s, 0.3);
  EXPECT_FALSE(s.settings.time_step_auto);
  EXPECT_DOUBLE_EQ(s.settings.time_step_s, 0.0002);
  World w(build_model(s));
  EXPECT_DOUBLE_EQ(w.time_step_s(), 0.0002);
}

struct BadScene {
  const char* yaml;
  std::vector<const char*> expected;  // every piece must be in the message
};

class BadScenes : public ::testing::TestWithParam<BadScene> {};

TEST_P(BadScenes, ErrorNamesKeyValueAndLine) {
  const std::string msg = scene_error(GetParam().yaml);
  ASSERT_FALSE(msg.empty()) << "scene loaded but should not:\n" << GetParam().yaml;
  for (const char* piece : GetParam().expected) {
    EXPECT_NE(msg.find(piece), std::string::npos) << "'" << piece << "' not in: " << msg;
  }
}

INSTANTIATE_TEST_SUITE_P(
    Scene, BadScenes,
    ::testing::Values(
        BadScene{"bodies:\n  - name: c\n    type: cloth\n    rows: 3\n    cols: 3\n    mass: 1\n"
                 "    stiffness: -5\n",
                 {"inline.yaml:7:", "bodies[0].stiffness", "must be >= 0", "-5"}},
        BadScene{"bodies:\n  - name: c\n    type: cloth\n    rows: 1\n    cols: 3\n    mass: 1\n"
                 "    stiffness: 5\n",
                 {"inline.yaml:4:", "bodies[0].rows", "must be >= 2, got 1"}},
        BadScene{"bodies:\n  - name: c\n    type: cloth\n    rows: 3\n    cols: 3\n    mass: 1\n"
                 "    stifness: 5\n",
                 {"inline.yaml:7:", "bodies[0].stifness", "unknown key"}},
        BadScene{"bodies:\n  - name: c\n    type: cloth\n    rows: 3\n    cols: 3\n    mass: -1\n"
                 "    stiffness: 5\n",
                 {":6:", "bodies[0].mass", "must be > 0 kg", "-1"}},
        BadScene{
            "bodies:\n  - name: c\n    type: cloth\n    rows: 3\n    cols: 3\n    stiffness: 5\n",
            {"bodies[0].mass", "missing"}},
        BadScene{"bodies:\n  - name: c\n    type: cloth\n    rows: 3\n    cols: 3\n    mass: 1\n"
                 "    node_mass: 1\n    stiffness: 5\n",
                 {"not both"}},
        BadScene{"bodies:\n  - name: c\n    type: cloth\n    rows: three\n    cols: 3\n",
                 {"inline.yaml:4:", "bodies[0].rows", "expected a number, got 'three'"}},
        BadScene{"bodies:\n  - name: c\n    type: cloth\n    rows: 2.5\n    cols: 3\n",
                 {"bodies[0].rows", "expected an integer, got '2.5'"}},
        BadScene{"bodies:\n  - name: c\n    type: blob\n",
                 {":3:", "bodies[0].type", "unknown body type 'blob'"}},
        BadScene{"bodies:\n  - name: c\n    type: cloth\n    rows: 3\n    cols: 3\n    mass: 1\n"
                 "    stiffness: 5\n    pinned: [0, 9]\n",
                 {":8:", "bodies[0].pinned[1]", "out of range 0..8", "got 9"}},
        BadScene{"bodies:\n  - name: c\n    type: cloth\n    rows: 3\n    cols: 3\n    mass: 1\n"
                 "    stiffness: 5\n    shear: {damping: 1}\n",
                 {"bodies[0].shear", "missing key 'stiffness'"}},
        BadScene{"bodies:\n  - name: c\n    type: cloth\n    rows: 3\n    cols: 3\n    mass: .nan\n"
                 "    stiffness: 5\n",
                 {"bodies[0].mass", "must be > 0 kg", "nan"}},
        BadScene{"time_step: -0.001\nbodies: [{name: r, type: rope, nodes: 2, node_mass: 1, "
                 "stiffness: 1}]\n",
                 {"inline.yaml:1:", "time_step", "must be > 0", "-0.001"}},
        BadScene{"time_step: fast\nbodies: []\n",
                 {"inline.yaml:1:", "time_step", "expected a number, got 'fast'"}},
        BadScene{"integrator: rk9\nbodies: []\n", {"inline.yaml:1:", "unknown integrator 'rk9'"}},
        BadScene{"environment_damping: -2\nbodies: [{name: r, type: rope, nodes: 2, node_mass: 1, "
                 "stiffness: 1}]\n",
                 {"inline.yaml:1:", "environment_damping", "must be >= 0", "-2"}},
        BadScene{"gravity: [0, 0]\nbodies: []\n",
                 {"inline.yaml:1:", "gravity", "expected a list of 3 numbers"}},
        BadScene{"bodies: []\n", {"bodies", "no body declared"}},
        BadScene{"frame_id: world\n", {"bodies", "missing"}},
        BadScene{"bodies:\n  - {name: c, type: cloth, rows: 3, cols: 3, mass: 1, stiffness: 5\n",
                 {"inline.yaml:", "YAML syntax error"}},
        BadScene{"- 1\n- 2\n", {"expected a map"}},
        BadScene{"bodies:\n  - {name: a, type: rope, nodes: 2, node_mass: 1, stiffness: 1}\n"
                 "  - {name: a, type: rope, nodes: 2, node_mass: 1, stiffness: 1}\n",
                 {"bodies[1].name", "duplicate body name 'a'"}},
        BadScene{"bodies:\n  - name: t\n    type: custom\n    nodes: [[0, 0, 0, 1], [1, 0, 0, 1]]\n"
                 "    springs: [[0, 2, 10, 0]]\n",
                 {":5:", "bodies[0].springs[0][1]", "out of range 0..1", "got 2"}},
        BadScene{
            "bodies:\n  - name: t\n    type: custom\n    nodes: [[0, 0, 0, 1], [1, 0, 0, 0]]\n",
            {"bodies[0].nodes[1][3]", "must be > 0 kg"}},
        BadScene{"bodies:\n  - name: t\n    type: custom\n    nodes: [[0, 0, 0, 1], [1, 0, 0, 1]]\n"
                 "    springs: [[0, 1, 10]]\n",
                 {"bodies[0].springs[0]", "expected [i, j, stiffness, damping]"}},
        BadScene{"bodies:\n  - name: t\n    type: custom\n    nodes: [[0, 0, 0, 1], [1, 0, 0, 1]]\n"
                 "    springs: [[1, 1, 10, 0]]\n",
                 {"two different nodes"}},
        BadScene{"bodies:\n  - {name: b, type: cube, cells: [2, 0, 2], mass: 1, stiffness: 10}\n",
                 {"bodies[0].cells[1]", "must be >= 1, got 0"}},
        BadScene{"bodies:\n  - {name: b, type: cube, cells: [2, 2, 2], mass: 1}\n",
                 {"bodies[0].stiffness", "missing"}},
        BadScene{"bodies:\n  - {name: r, type: rope, nodes: 3, start: [0, 0, 0], end: [0, 0, 0], "
                 "mass: 1,"
                 " stiffness: 1}\n",
                 {"bodies[0].end", "must differ from start"}},
        BadScene{"bodies:\n  - {name: c, type: cloth, rows: 3, cols: 3, mass: 1, stiffness: 1,"
                 " size: [1, 0]}\n",
                 {"bodies[0].size[1]", "must be > 0 m, got 0"}}));

// The safety factor has one range everywhere, [0.001, 1]: scene files, state files and live
// tuning (a factor of 1e-300 once asked for 2^31 - 1 substeps per outer step), with the same
// messages (checks.h).
TEST(SceneSettings, SafetyFactorHasTheRangeOfLiveTuning) {
  const std::string rope =
      "bodies: [{name: r, type: rope, nodes: 2, node_mass: 1, stiffness: 1}]\n";
  const std::string tiny = scene_error("safety_factor: 1e-4\n" + rope);
  EXPECT_EQ(tiny, "inline.yaml:1: safety_factor: must be at least 0.001 (the substeps would grow "
                  "more than 1000 times), got 0.0001");
  const std::string far = scene_error("frame_id: world\nsafety_factor: 1e-300\n" + rope);
  EXPECT_EQ(far.rfind("inline.yaml:2: safety_factor: must be at least 0.001", 0), 0u) << far;
  EXPECT_EQ(scene_error("safety_factor: 1.5\n" + rope),
            "inline.yaml:1: safety_factor: must be in (0, 1], got 1.5");
  EXPECT_NE(scene_error("safety_factor: 0\n" + rope), "");
  EXPECT_EQ(scene_error("safety_factor: 0.001\n" + rope), "");  // both ends are in
  EXPECT_EQ(scene_error("safety_factor: 1\n" + rope), "");
  const double inf = std::numeric_limits<double>::infinity();
  for (double f : {std::nan(""), -inf, -1.0, -0.0, 0.0, std::numeric_limits<double>::denorm_min(),
                   1e-300, 1e-4, 9.99e-4, 1e-3, 0.5, 1.0, 1.0000001, 1.5, inf}) {
    World world(test::model_from_yaml(rope));
    const Status live = world.set_safety_factor(f);
    Settings s;
    s.safety_factor = f;
    EXPECT_EQ(s.validate().ok, live.ok) << f;
    EXPECT_EQ(s.validate().message, live.message) << f;
  }
}

TEST(SceneFile, MissingFileIsAnError) {
  try {
    load_scene_file("no/such/scene.yaml");
    FAIL() << "no error";
  } catch (const SceneError& e) {
    EXPECT_NE(std::string(e.what()).find("no/such/scene.yaml: cannot open scene file"),
              std::string::npos);
  }
}

}  // namespace
}  // namespace mass_spring_sim
