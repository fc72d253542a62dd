// Exact node, spring and triangle counts and index layouts of every builder.
#include <gtest/gtest.h>

#include <set>
#include <utility>

#include "test_util.h"

namespace mass_spring_sim {
namespace {

using test::model_from_yaml;

int count_family(const Model& m, SpringFamily f) {
  int n = 0;
  for (SpringFamily g : m.springs.family) n += (g == f);
  return n;
}

// No spring joins the same pair of nodes twice.
void expect_unique_springs(const Model& m) {
  std::set<std::pair<int, int>> pairs;
  for (int s = 0; s < m.spring_count(); ++s) {
    const int a = std::min(m.springs.i[s], m.springs.j[s]);
    const int b = std::max(m.springs.i[s], m.springs.j[s]);
    EXPECT_NE(a, b);
    EXPECT_TRUE(pairs.insert({a, b}).second) << "spring " << a << "-" << b << " twice";
  }
}

TEST(Cloth, CountsAndIndexLayout) {
  const Model m = model_from_yaml(R"(
bodies:
  - {name: c, type: cloth, rows: 4, cols: 6, size: [1.0, 0.6], origin: [1, 2, 3], mass: 0.24,
     stiffness: 100})");
  ASSERT_EQ(m.node_count(), 24);
  // Edge springs only: rows*(cols-1) + cols*(rows-1).
  EXPECT_EQ(m.spring_count(), 4 * 5 + 6 * 3);
  EXPECT_EQ(count_family(m, SpringFamily::kEdge), 38);
  EXPECT_EQ(static_cast<int>(m.triangles.size()), 2 * 3 * 5);
  // Node (r, c) = r*cols + c at origin + (c*dx, r*dy, 0), dx = 1.0/5, dy = 0.6/3.
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 6; ++c) {
      const Eigen::Vector3d x = m.initial_positions.col(r * 6 + c);
      EXPECT_NEAR(x.x(), 1.0 + c * 0.2, 1e-12);
      EXPECT_NEAR(x.y(), 2.0 + r * 0.2, 1e-12);
      EXPECT_NEAR(x.z(), 3.0, 1e-12);
    }
  }
  for (double mass : m.mass) EXPECT_DOUBLE_EQ(mass, 0.01);
  for (int s = 0; s < m.spring_count(); ++s) EXPECT_NEAR(m.springs.rest_length[s], 0.2, 1e-12);
  expect_unique_springs(m);
}

TEST(Cloth, ShearAndBendOnlyWhenDeclared) {
  const Model m = model_from_yaml(R"(
bodies:
  - {name: c, type: cloth, rows: 20, cols: 20, node_mass: 0.001, stiffness: 500, damping: 0.1,
     shear: {stiffness: 200, damping: 0.02}, bend: {stiffness: 50}})");
  EXPECT_EQ(count_family(m, SpringFamily::kEdge), 2 * 20 * 19);
  EXPECT_EQ(count_family(m, SpringFamily::kShear), 2 * 19 * 19);
  EXPECT_EQ(count_family(m, SpringFamily::kBend), 2 * 20 * 18);
  EXPECT_EQ(m.spring_count(), 760 + 722 + 720);
  expect_unique_springs(m);
  for (int s = 0; s < m.spring_count(); ++s) {
    switch (m.springs.family[s]) {
      case SpringFamily::kEdge:
        EXPECT_EQ(m.springs.stiffness[s], 500);
        EXPECT_EQ(m.springs.damping[s], 0.1);
        break;
      case SpringFamily::kShear:
        EXPECT_EQ(m.springs.stiffness[s], 200);
        EXPECT_EQ(m.springs.damping[s], 0.02);
        break;
      case SpringFamily::kBend:
        EXPECT_EQ(m.springs.stiffness[s], 50);
        EXPECT_EQ(m.springs.damping[s], 0.0);
        break;
      default:
        ADD_FAILURE() << "unexpected family";
    }
  }
  const Model plain = model_from_yaml(R"(
bodies: [{name: c, type: cloth, rows: 20, cols: 20, node_mass: 0.001, stiffness: 500}])");
  EXPECT_EQ(plain.spring_count(), 760);
  EXPECT_FALSE(plain.has_spring_damping());
}

TEST(Cube, CountsOfEveryFamily) {
  const Model m = model_from_yaml(R"(
bodies: [{name: b, type: cube, cells: [2, 3, 4], size: [0.2, 0.3, 0.4], mass: 6.0,
          stiffness: 1000}])");
  const int nx = 2, ny = 3, nz = 4;
  ASSERT_EQ(m.node_count(), (nx + 1) * (ny + 1) * (nz + 1));
  const int edges = nx * (ny + 1) * (nz + 1) + (nx + 1) * ny * (nz + 1) + (nx + 1) * (ny + 1) * nz;
  const int faces = 2 * ((nx + 1) * ny * nz + nx * (ny + 1) * nz + nx * ny * (nz + 1));
  const int space = 4 * nx * ny * nz;
  EXPECT_EQ(count_family(m, SpringFamily::kEdge), edges);  // 133
  EXPECT_EQ(count_family(m, SpringFamily::kFaceDiagonal), faces);  // 196
  EXPECT_EQ(count_family(m, SpringFamily::kSpaceDiagonal), space);  // 96
  EXPECT_EQ(m.spring_count(), 133 + 196 + 96);
  expect_unique_springs(m);  // a spring shared by two cells is created once
  EXPECT_EQ(static_cast<int>(m.triangles.size()), 4 * (nx * ny + ny * nz + nx * nz));
  // Node (i, j, k) = (k*(ny+1) + j)*(nx+1) + i at (i*0.1, j*0.1, k*0.1).
  for (int k = 0; k <= nz; ++k)
    for (int j = 0; j <= ny; ++j)
      for (int i = 0; i <= nx; ++i) {
        const Eigen::Vector3d x = m.initial_positions.col((k * (ny + 1) + j) * (nx + 1) + i);
        EXPECT_LT((x - Eigen::Vector3d(i * 0.1, j * 0.1, k * 0.1)).norm(), 1e-12);
      }
  for (double mass : m.mass) EXPECT_DOUBLE_EQ(mass, 6.0 / 60);
}

TEST(Cube, SurfaceTrianglesFaceOutward) {
  const Model m = model_from_yaml(R"(
bodies: [{name: b, type: cube, cells: [3, 2, 2], size: [0.3, 0.2, 0.2], node_mass: 0.01,
          stiffness: 1000}])");
  const Eigen::Vector3d center(0.15, 0.1, 0.1);
  for (const auto& t : m.triangles) {
    const Eigen::Vector3d a = m.initial_positions.col(t[0]);
    const Eigen::Vector3d b = m.initial_positions.col(t[1]);
    const Eigen::Vector3d c = m.initial_positions.col(t[2]);
    const Eigen::Vector3d normal = (b - a).cross(c - a);
    EXPECT_GT(normal.dot((a + b + c) / 3.0 - center), 0.0);
  }
}

TEST(Cube, FamiliesAreSwitchable) {
  const Model m = model_from_yaml(R"(
bodies: [{name: b, type: cube, cells: [2, 2, 2], node_mass: 0.01, stiffness: 1000,
          face_diagonals: false, space_diagonals: {stiffness: 300, damping: 0.5}}])");
  EXPECT_EQ(count_family(m, SpringFamily::kEdge), 3 * 2 * 3 * 3);
  EXPECT_EQ(count_family(m, SpringFamily::kFaceDiagonal), 0);
  EXPECT_EQ(count_family(m, SpringFamily::kSpaceDiagonal), 32);
  for (int s = 0; s < m.spring_count(); ++s) {
    if (m.springs.family[s] == SpringFamily::kSpaceDiagonal) {
      EXPECT_EQ(m.springs.stiffness[s], 300);
      EXPECT_EQ(m.springs.damping[s], 0.5);
      EXPECT_NEAR(m.springs.rest_length[s], std::sqrt(3.0) * 0.5, 1e-12);
    }
  }
}

TEST(Rope, NodesFromStartToEnd) {
  const Model m = model_from_yaml(R"(
bodies: [{name: r, type: rope, nodes: 5, start: [0, 0, 2], end: [0, 0, 0], mass: 1.0,
          stiffness: 100, bend: {stiffness: 10}}])");
  ASSERT_EQ(m.node_count(), 5);
  EXPECT_EQ(count_family(m, SpringFamily::kEdge), 4);
  EXPECT_EQ(count_family(m, SpringFamily::kBend), 3);
  EXPECT_TRUE(m.initial_positions.col(0).isApprox(Eigen::Vector3d(0, 0, 2)));
  EXPECT_NEAR(m.initial_positions(2, 4), 0.0, 1e-15);
  EXPECT_NEAR(m.initial_positions(2, 1), 1.5, 1e-15);
  EXPECT_TRUE(m.triangles.empty());
}

TEST(Custom, RestLengthDefaultsToInitialDistance) {
  const Model m = model_from_yaml(R"(
bodies:
  - name: tri
    type: custom
    nodes: [[0, 0, 0, 1.0], [3, 0, 0, 2.0], [0, 4, 0, 0.5]]
    springs: [[0, 1, 10, 0.1], [1, 2, 20, 0.2, 4.0]]
    triangles: [[0, 1, 2]]
    velocities: [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
    pinned: [2])");
  ASSERT_EQ(m.node_count(), 3);
  ASSERT_EQ(m.spring_count(), 2);
  EXPECT_DOUBLE_EQ(m.springs.rest_length[0], 3.0);
  EXPECT_DOUBLE_EQ(m.springs.rest_length[1], 4.0);
  EXPECT_DOUBLE_EQ(m.mass[1], 2.0);
  EXPECT_DOUBLE_EQ(m.inv_mass[2], 2.0);
  EXPECT_EQ(m.initial_velocities(1, 1), 1.0);
  EXPECT_EQ(m.initially_pinned, (std::vector<std::uint8_t>{0, 0, 1}));
  EXPECT_EQ(m.triangles.size(), 1u);
}

TEST(Bodies, GlobalIndicesFollowBodyOrder) {
  const Model m = model_from_yaml(R"(
bodies:
  - {name: a, type: rope, nodes: 3, node_mass: 0.1, stiffness: 10, pinned: [0]}
  - {name: b, type: cloth, rows: 2, cols: 2, node_mass: 0.1, stiffness: 10, pinned: [3]})");
  ASSERT_EQ(m.bodies.size(), 2u);
  EXPECT_EQ(m.bodies[1].first_node, 3);
  EXPECT_EQ(m.bodies[1].node_count, 4);
  EXPECT_EQ(m.bodies[1].first_spring, 2);
  EXPECT_EQ(m.bodies[1].spring_count, 4);
  EXPECT_EQ(m.initially_pinned[0], 1);
  EXPECT_EQ(m.initially_pinned[6], 1);
  EXPECT_EQ(m.find_body("b"), 1);
  EXPECT_EQ(m.find_body("nope"), -1);
}

}  // namespace
}  // namespace mass_spring_sim
