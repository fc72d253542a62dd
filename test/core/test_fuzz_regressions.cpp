// Inputs found by the scene-loader fuzzer (fuzz/fuzz_scene.cpp, scripts/fuzz.sh), kept as
// regression tests, and the scene size limits (SceneLimits, scene.h) that the first finding
// led to. Each case was a sanitizer report or a broken model before the fix; now it is a clear
// SceneError naming the key.
#include <gtest/gtest.h>

#include <limits>

#include "test_util.h"

namespace mass_spring_sim {
namespace {

// The message of the SceneError that `yaml` raises under `limits`, or "" if it builds.
std::string error_with(const std::string& yaml, const SceneLimits& limits) {
  try {
    build_model(parse_scene(yaml, "fuzz.yaml"), limits);
  } catch (const SceneError& e) {
    return e.what();
  }
  return "";
}

void expect_pieces(const std::string& msg, std::initializer_list<const char*> pieces) {
  ASSERT_FALSE(msg.empty()) << "scene built but should not";
  for (const char* p : pieces) EXPECT_NE(msg.find(p), std::string::npos) << p << " not in: " << msg;
}

// Finding 1 (UBSan, signed overflow in build_cloth: rows * cols in int). The loops that
// followed would have asked for 10^10 nodes. Now refused before anything is allocated.
TEST(FuzzRegression, HugeClothIsRefusedNamingRows) {
  expect_pieces(test::scene_error("bodies:\n  - {name: c, type: cloth, rows: 100000, cols: 100000,"
                                  " mass: 1, stiffness: 1}\n"),
                {"inline.yaml:2:", "bodies[0].rows", "scene too large", "100000 x 100000",
                 "10000000000 nodes", "limit 1000000 nodes"});
  expect_pieces(test::scene_error("bodies:\n  - {name: c, type: cloth, rows: 1000000000,"
                                  " cols: 1000000000, mass: 1, stiffness: 1}\n"),
                {"bodies[0].rows", "scene too large", "1000000000000000000 nodes"});
}

TEST(FuzzRegression, HugeCubeAndRopeAreRefused) {
  // (nx + 1)(ny + 1)(nz + 1) ~ 1e27 overflows even 64-bit integers: counted in double.
  expect_pieces(test::scene_error("bodies:\n  - {name: b, type: cube, cells: [1000000000, "
                                  "1000000000, 1000000000], mass: 1, stiffness: 1}\n"),
                {":2:", "bodies[0].cells", "scene too large", "1e+27 nodes"});
  expect_pieces(test::scene_error("bodies:\n  - {name: r, type: rope, nodes: 1000000000, mass: 1,"
                                  " stiffness: 1}\n"),
                {"bodies[0].nodes", "scene too large", "limit 1000000 nodes"});
}

TEST(FuzzRegression, SpringLimitCountsEveryFamily) {
  // 1000 x 1000 nodes are allowed, but edges + shear + bend make ~6e6 springs (> 5e6).
  const std::string msg = test::scene_error(
      "bodies:\n  - {name: c, type: cloth, rows: 1000, cols: 1000, mass: 1, stiffness: 1,"
      " shear: {stiffness: 1}, bend: {stiffness: 1}}\n");
  expect_pieces(msg, {"bodies[0].rows", "5990002 springs", "limit 5000000 springs"});
}

TEST(FuzzRegression, LimitsAreOverTheWholeScene) {
  SceneLimits limits;
  limits.max_nodes = 20;
  limits.max_springs = 1000;
  const std::string two = "bodies:\n  - {name: a, type: rope, nodes: 12, mass: 1, stiffness: 1}\n"
                          "  - {name: b, type: rope, nodes: 9, mass: 1, stiffness: 1}\n";
  expect_pieces(error_with(two, limits),
                {"bodies[1].nodes", "9 nodes (+ 12 in the bodies before)", "limit 20 nodes"});
  limits.max_nodes = 21;  // exactly at the limit builds
  EXPECT_EQ(error_with(two, limits), "");
  limits.max_springs = 18;  // 11 + 8 springs
  expect_pieces(error_with(two, limits), {"bodies[1].nodes", "limit 18 springs"});
}

TEST(FuzzRegression, CustomBodiesAreLimitedToo) {
  SceneLimits limits;
  limits.max_nodes = 2;
  limits.max_springs = 1;
  expect_pieces(error_with("bodies:\n  - name: t\n    type: custom\n    nodes: [[0, 0, 0, 1], "
                           "[1, 0, 0, 1], [2, 0, 0, 1]]\n",
                           limits),
                {"bodies[0].nodes", "3 listed", "limit 2 nodes"});
  expect_pieces(error_with("bodies:\n  - name: t\n    type: custom\n    nodes: [[0, 0, 0, 1], "
                           "[1, 0, 0, 1]]\n    springs: [[0, 1, 1, 0], [1, 0, 1, 0]]\n",
                           limits),
                {"bodies[0].springs", "2 listed", "limit 1 springs"});
}

TEST(FuzzRegression, LimitsAboveIntMaxActAsIntMax) {
  // Node indices are int: a caller's huge limit must not let rows * cols overflow again.
  SceneLimits limits;
  limits.max_nodes = std::numeric_limits<std::int64_t>::max();
  limits.max_springs = std::numeric_limits<std::int64_t>::max();
  expect_pieces(error_with("bodies:\n  - {name: c, type: cloth, rows: 1000000000, cols: 1000000000,"
                           " mass: 1, stiffness: 1}\n",
                           limits),
                {"bodies[0].rows", "limit 2147483647 nodes"});
}

// Finding 2 (fuzz_scene's model check): finite sizes near 1e308 gave infinite face-diagonal
// rest lengths (the squared distance overflows), then NaN forces at the first step.
TEST(FuzzRegression, OverflowingGeometryIsRefused) {
  expect_pieces(test::scene_error("integrator: implicit_euler\ntime_step: 5.001\nbodies:\n"
                                  "  - name: cube\n    type: cube\n    cells: [1, 2, 2]\n"
                                  "    size: [0.21e308, 0.1, 0.2]\n    node_mass: 0.01\n"
                                  "    stiffness: 1000\n    damping: 0.1\n"
                                  "    face_diagonals: {stiffness: 400}\n"
                                  "    space_diagonals: false\n    velocity: [0, 0, 1]\n"),
                {"bodies[0].size", "rest lengths overflow"});
  // origin + size past the largest double: infinite positions.
  expect_pieces(test::scene_error("bodies:\n  - {name: c, type: cloth, rows: 2, cols: 2, mass: 1,"
                                  " stiffness: 1, origin: [1.5e308, 0, 0], size: [1e308, 1]}\n"),
                {"bodies[0].size", "node positions overflow"});
  expect_pieces(test::scene_error("bodies:\n  - {name: r, type: rope, nodes: 3, mass: 1,"
                                  " stiffness: 1, start: [-1e308, 0, 0], end: [1e308, 0, 0]}\n"),
                {"bodies[0].end", "overflow"});
}

// Finding 3 (fuzz_scene's model check, CI burst): a denormal node mass is > 0 but 1 / m is +inf,
// so the inverse masses were not finite. The message names the key and the mass.
TEST(FuzzRegression, MassTooSmallToInvertIsRefused) {
  expect_pieces(test::scene_error("integrator: implicit_euler\ntime_step: 1.001\nbodies:\n"
                                  "  - name: cube\n    type: cube\n    cells: [2, 2, 1]\n"
                                  "    size: [0.2, 0.1, 0.2]\n    node_mass: 0.011e-320\n"
                                  "    stiffness: 1000\n    damping: 0.1\n"
                                  "    face_diagonals: {stiffness: 400}\n"
                                  "    space_diagonals: false\n    velocity: [0, 0, 1]\n"),
                {"bodies[0].node_mass", "too small", "1 / m is not finite"});
  // A total mass spread over many nodes underflows the same way.
  expect_pieces(test::scene_error("bodies:\n  - {name: c, type: cloth, rows: 3, cols: 3,"
                                  " mass: 1e-310, stiffness: 1}\n"),
                {"bodies[0].mass", "too small"});
  // The smallest normal double still inverts: accepted.
  EXPECT_NO_THROW(build_model(parse_scene("bodies:\n  - {name: c, type: cloth, rows: 2, cols: 2,"
                                          " node_mass: 1e-300, stiffness: 1}\n")));
}

}  // namespace
}  // namespace mass_spring_sim
