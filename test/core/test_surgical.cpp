// Scene features for surgical and manipulation prototyping: tearing, tool contact, the load on
// pins and grasps, and the state hash of record and replay.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <sstream>

#include "test_util.h"

namespace mass_spring_sim {
namespace {

using test::model_from_yaml;

TEST(Tearing, AStretchedSpringBreaksAndOnlyItDoes) {
  // A rope of 5 nodes, top pinned, tear strain 0.5: pulling the bottom node 1 m down stretches
  // the last springs beyond 1.5 l0 and they break, one by one from the most stretched.
  World w(model_from_yaml(R"(
environment_damping: 2
bodies: [{name: r, type: rope, nodes: 5, start: [0, 0, 0], end: [0, 0, -0.4], node_mass: 0.01,
          stiffness: 100, damping: 0.01, tear_strain: 0.5, pinned: [0]}])"));
  EXPECT_TRUE(w.model().has_tearing);
  EXPECT_DOUBLE_EQ(w.model().springs.tear_length[0], 0.15);
  const double dt_before = w.critical_time_step_s();
  ASSERT_TRUE(w.grab("r", 4, Eigen::Vector3d(0, 0, -1.4)));
  w.step_n(200);
  const std::vector<int> torn = w.take_torn_springs();
  ASSERT_FALSE(torn.empty());
  EXPECT_EQ(torn.front(), 3);  // the spring at the grabbed end went first
  EXPECT_EQ(w.active_springs().size(), 4 - static_cast<int>(torn.size()));
  EXPECT_TRUE(w.take_torn_springs().empty());  // taken once
  EXPECT_NE(w.critical_time_step_s(), dt_before);  // re-estimated
  EXPECT_TRUE(w.state().x.allFinite());
}

TEST(Tearing, NothingTearsWithoutATearStrainAndClothLosesItsSurface) {
  World plain(model_from_yaml(R"(
bodies: [{name: c, type: cloth, rows: 6, cols: 6, mass: 0.05, stiffness: 100, pinned: [0, 5]}])"));
  EXPECT_FALSE(plain.model().has_tearing);
  // A cloth whose edges tear at 30 %: dragging a corner far rips the cloth there.
  World w(model_from_yaml(R"(
environment_damping: 1
bodies: [{name: c, type: cloth, rows: 6, cols: 6, size: [0.5, 0.5], mass: 0.05, stiffness: 100,
          tear_strain: 0.3, shear: {stiffness: 40, tear_strain: 0.3}, pinned: [0, 5]}])"));
  const int triangles = static_cast<int>(w.live_triangles().size());
  ASSERT_TRUE(w.grab("c", 35, Eigen::Vector3d(3.0, 3.0, 0.0)));
  w.step_n(300);
  EXPECT_GT(w.take_torn_springs().size(), 0u);
  EXPECT_LT(static_cast<int>(w.live_triangles().size()), triangles);
  // The scene validates the key.
  EXPECT_NE(test::scene_error("bodies: [{name: r, type: rope, nodes: 3, node_mass: 1, "
                              "stiffness: 1, tear_strain: -0.1}]")
                .find("bodies[0].tear_strain: must be >= 0"),
            std::string::npos);
}

TEST(Reactions, PinsCarryTheWeightOfAClothAtRest) {
  World w(model_from_yaml(R"(
environment_damping: 3
bodies: [{name: c, type: cloth, rows: 10, cols: 10, size: [0.5, 0.5], mass: 0.2,
          stiffness: 200, damping: 0.02, shear: {stiffness: 80}, pinned: [0, 9]}])"));
  w.step_n(static_cast<int>(15.0 / w.time_step_s()));
  Eigen::Vector3d f, m, c;
  ASSERT_TRUE(w.group_load("c", {0, 9}, &f, &m, &c));
  EXPECT_NEAR(f.z() / (-0.2 * 9.81), 1.0, 1e-3);  // the whole weight, pins included
  EXPECT_LT(std::abs(f.x()) + std::abs(f.y()), 1e-3 * 0.2 * 9.81);
  // Each pin alone carries half (by symmetry).
  Eigen::Vector3d f0;
  ASSERT_TRUE(w.group_load("c", {0}, &f0, nullptr, nullptr));
  EXPECT_NEAR(f0.z() / f.z(), 0.5, 1e-3);
  EXPECT_FALSE(w.group_load("c", {100}, &f, &m, &c).ok);
}

TEST(Contact, ClothDropsOntoAPlaneAndStaysAbove) {
  World w(model_from_yaml(R"(
environment_damping: 1
obstacles: [{name: table, type: plane, point: [0, 0, 0], normal: [0, 0, 1]}]
bodies: [{name: c, type: cloth, rows: 8, cols: 8, size: [0.5, 0.5], origin: [0, 0, 0.3],
          mass: 0.05, stiffness: 100, damping: 0.01}])"));
  for (int n = 0; n < 3000; ++n) {
    ASSERT_TRUE(w.step());
    ASSERT_GE(w.state().x.row(2).minCoeff(), -1e-12) << "step " << n;
  }
  EXPECT_LT(w.state().x.row(2).maxCoeff(), 0.01);  // it lies on the table
}

TEST(Contact, AFastInstrumentPushesTissueAndDoesNotTunnel) {
  // A capsule tool sweeps down through a pinned cloth at 2 m/s: every step no node is inside.
  // (Without the key surface contact is per node: a tool thinner than the node spacing slips
  // between nodes; test_contact_surface.cpp.)
  World w(model_from_yaml(R"(
environment_damping: 1
obstacles: [{name: tool, type: capsule, a: [0.25, -0.2, 0.3], b: [0.25, 0.7, 0.3], radius: 0.1}]
bodies: [{name: c, type: cloth, rows: 10, cols: 10, size: [0.5, 0.5], origin: [0, 0, 0],
          mass: 0.05, stiffness: 200, damping: 0.02, pinned: [0, 9, 90, 99]}])"));
  const double dt = w.time_step_s();
  int recoveries = 0;
  for (int n = 0; n < static_cast<int>(0.3 / dt); ++n) {
    const double z = -2.0 * n * dt;  // the tool moves down by up to 0.6 m
    ASSERT_TRUE(w.set_obstacle_pose("tool", Eigen::Isometry3d(Eigen::Translation3d(0, 0, z))));
    if (!w.step()) {  // recovered like the node does (see ClothDrapesOverASphere)
      ++recoveries;
      w.recover();
      continue;  // rolled back to an earlier state: checked again after the next step
    }
    const double axis_z = 0.3 + z;
    for (int i = 0; i < w.model().node_count(); ++i) {
      const Eigen::Vector3d x = w.state().x.col(i);
      const double d = std::hypot(x.x() - 0.25, x.z() - axis_z);  // distance to the tool's axis
      if (x.y() > -0.2 && x.y() < 0.7) {
        ASSERT_GE(d, 0.1 - 1e-9) << "node " << i;
      }
    }
  }
  EXPECT_LE(recoveries, 2);
  EXPECT_LT(w.state().x(2, 45), -0.1);  // the middle was pushed down
  EXPECT_FALSE(w.set_obstacle_pose("scalpel", Eigen::Isometry3d::Identity()).ok);
  EXPECT_EQ(w.set_obstacle_pose("tool", Eigen::Isometry3d(Eigen::Translation3d(0, 5e9, 0))).message,
            "pose of obstacle 'tool': must be finite and within 1e+09 m, got (0, 5e+09, 0)");
  EXPECT_NE(
      test::scene_error("obstacles: [{name: s, type: sphere, center: [0, 0, 0], radius: -1}]\n"
                        "bodies: [{name: r, type: rope, nodes: 3, node_mass: 1, stiffness: 1}]")
          .find("obstacles[0].radius: must be > 0 m, got -1"),
      std::string::npos);
}

TEST(Contact, ClothDrapesOverASphere) {
  World w(model_from_yaml(R"(
environment_damping: 1
obstacles: [{name: ball, type: sphere, center: [0.25, 0.25, 0], radius: 0.15}]
bodies: [{name: c, type: cloth, rows: 12, cols: 12, size: [0.5, 0.5], origin: [0, 0, 0.2],
          mass: 0.05, stiffness: 200, damping: 0.02}])"));
  // Draped over the sphere, this edge-only cloth needs a smaller step than the flat estimate
  // (measured: central difference unstable at 0.81 dt_cr, stable at 0.6; cause in the next
  // test). The world detects it, rolls back and recovers with smaller steps.
  int recoveries = 0;
  for (int n = 0; n < 4000; ++n) {
    if (!w.step()) {
      ++recoveries;
      w.recover();
    }
  }
  EXPECT_LE(recoveries, 2);
  EXPECT_TRUE(w.state().x.allFinite());
  for (int i = 0; i < w.model().node_count(); ++i) {
    EXPECT_GE((w.state().x.col(i) - Eigen::Vector3d(0.25, 0.25, 0)).norm(), 0.15 - 1e-9);
  }
  EXPECT_LT(w.state().x(2, 0), 0.0);  // the corners hang below the top of the ball
}

TEST(Contact, ClothDrapesOverASphereWithNoBlowUpAtTheAnyConfigurationStep) {
  // The cause of the recoveries above: the corners fold along the diagonals, a node's edge
  // springs line up and omega_max grows past the flat estimate (test_stability.cpp). The
  // direction-free bound holds for the folded shapes too: not one blow-up.
  World w(model_from_yaml(R"(
environment_damping: 1
time_step_bound: any_configuration
obstacles: [{name: ball, type: sphere, center: [0.25, 0.25, 0], radius: 0.15}]
bodies: [{name: c, type: cloth, rows: 12, cols: 12, size: [0.5, 0.5], origin: [0, 0, 0.2],
          mass: 0.05, stiffness: 200, damping: 0.02}])"));
  for (int n = 0; n < 4000; ++n) ASSERT_TRUE(w.step()) << "step " << n;
  EXPECT_TRUE(w.check_stability());
  EXPECT_EQ(w.instability_events(), 0);
  EXPECT_LT(w.state().x(2, 0), 0.0);
}

TEST(Materials, ClothStripTensileStiffnessIsEAOverL) {
  // A strip 3 m x 0.5 m of E = 1e5 Pa, t = 1 mm (E t = 100 N/m), clamped at both ends; the right
  // end is pulled 3 cm (1 % strain). Its stiffness F / delta must be E t W / L = 16.67 N/m.
  World w(model_from_yaml(R"(
gravity: [0, 0, 0]
environment_damping: 8
bodies:
  - {name: strip, type: cloth, rows: 6, cols: 31, size: [3.0, 0.5], youngs_modulus: 1.0e5,
     thickness: 0.001, density: 1000, damping: 0.01})"));
  // Lumped by area: a corner has one cell of 0.1 m x 0.1 m, a quarter of rho t A_cell.
  EXPECT_DOUBLE_EQ(w.model().mass[0], 1000 * 0.001 * 0.01 / 4);
  std::vector<int> left, right;
  std::vector<Eigen::Vector3d> pulled;
  for (int r = 0; r < 6; ++r) {
    left.push_back(r * 31);
    right.push_back(r * 31 + 30);
    pulled.push_back(w.state().x.col(r * 31 + 30) + Eigen::Vector3d(0.03, 0, 0));
  }
  ASSERT_TRUE(w.pin("strip", left, true));
  ASSERT_TRUE(w.pin("strip", right, true, pulled));
  w.step_n(static_cast<int>(20.0 / w.time_step_s()));
  EXPECT_LT(w.state().v.cwiseAbs().maxCoeff(), 1e-6);  // at rest
  Eigen::Vector3d f, m, c;
  ASSERT_TRUE(w.group_load("strip", right, &f, &m, &c));
  const double stiffness = -f.x() / 0.03;
  EXPECT_NEAR(stiffness / (100.0 * 0.5 / 3.0), 1.0, 0.05) << stiffness;
  // Only Poisson's ratio 1/3 can be represented: anything else is refused, naming why.
  EXPECT_NE(
      test::scene_error("bodies: [{name: c, type: cloth, rows: 3, cols: 3, youngs_modulus: 1e5,"
                        " thickness: 0.001, density: 1000, poisson_ratio: 0.45}]")
          .find("bodies[0].poisson_ratio: a spring lattice (edges and both diagonals) can "
                "only represent a Poisson's ratio of 1/3"),
      std::string::npos);
  EXPECT_NE(
      test::scene_error("bodies: [{name: c, type: cloth, rows: 3, cols: 3, youngs_modulus: 1e5,"
                        " density: 1000}]")
          .find("bodies[0].thickness: missing"),
      std::string::npos);
}

// Compression of a material cube between two frictionless planes (test::compression_test): the
// bottom face rests on a table, a plate pushes the top face down by 1 % of the height; the
// effective E and Poisson's ratio must be those of material_cube (builders.cpp): E and 1/4.
test::Compression compress(const std::string& cells, const Eigen::Vector3d& size, double E) {
  std::ostringstream yaml;
  yaml << "gravity: [0, 0, 0]\nenvironment_damping: 60\n"
       << "obstacles: [{name: table, type: plane, point: [0, 0, 0], normal: [0, 0, 1]},\n"
       << "            {name: plate, type: plane, point: [0, 0, " << size.z()
       << "], normal: [0, 0, -1]}]\n"
       << "bodies: [{name: b, type: cube, cells: " << cells << ", size: [" << size.x() << ", "
       << size.y() << ", " << size.z() << "], youngs_modulus: " << E
       << ", poisson_ratio: 0.25, density: 1000}]\n";
  World w(model_from_yaml(yaml.str()));
  const test::Compression c = test::compression_test(w, 2, size.z(), size.x() * size.y());
  EXPECT_LT(c.residual_speed_m_per_s, 1e-6);  // at rest
  std::printf("cube %s in compression: E_eff / E = %.4f, nu_eff = %.4f\n", cells.c_str(),
              c.youngs_modulus_pa / E, c.poisson_ratio);
  return c;
}

TEST(Materials, CubeCompressionGivesYoungsModulusAndPoissonRatio) {
  const test::Compression c = compress("[4, 4, 4]", Eigen::Vector3d(0.1, 0.1, 0.1), 1.0e4);
  EXPECT_NEAR(c.youngs_modulus_pa / 1.0e4, 1.0, 0.10) << c.youngs_modulus_pa;
  EXPECT_NEAR(c.poisson_ratio / 0.25, 1.0, 0.10) << c.poisson_ratio;
  // A slender column of other cell counts: the constants do not depend on the lattice size.
  const test::Compression col = compress("[2, 3, 8]", Eigen::Vector3d(0.02, 0.03, 0.08), 5.0e4);
  EXPECT_NEAR(col.youngs_modulus_pa / 5.0e4, 1.0, 0.10) << col.youngs_modulus_pa;
  EXPECT_NEAR(col.poisson_ratio / 0.25, 1.0, 0.10) << col.poisson_ratio;
}

TEST(Materials, CubeMaterialConstantsAndErrors) {
  const Model m = model_from_yaml(
      "bodies: [{name: b, type: cube, cells: [2, 2, 2], size: [0.2, 0.2, 0.2], "
      "youngs_modulus: 1000, density: 500}]");
  // Lumped by volume (cells of 0.1 m): rho V_cell / 8 at a corner, rho V_cell at the centre.
  EXPECT_DOUBLE_EQ(m.mass[0], 500 * 0.001 / 8);
  EXPECT_DOUBLE_EQ(m.mass[13], 500 * 0.001);
  // E h = 100 N/m: an inner edge 3/5 E h, one on a face half that, one on a block edge a
  // quarter; an inner face diagonal 1/5 E h, one on the surface half; space diagonals 3/20 E h.
  auto stiffness = [&m](int a, int b) {
    for (int s = 0; s < m.spring_count(); ++s) {
      if ((m.springs.i[s] == a && m.springs.j[s] == b) ||
          (m.springs.i[s] == b && m.springs.j[s] == a)) {
        return m.springs.stiffness[s];
      }
    }
    return -1.0;
  };
  // Node (i, j, k) = 9 k + 3 j + i; 13 is the centre.
  EXPECT_DOUBLE_EQ(stiffness(13, 14), 60.0);  // centre to +x face centre: 4 cells
  EXPECT_DOUBLE_EQ(stiffness(4, 5), 30.0);    // in the bottom face: 2 cells
  EXPECT_DOUBLE_EQ(stiffness(0, 1), 15.0);    // on a block edge: 1 cell
  EXPECT_DOUBLE_EQ(stiffness(13, 17), 20.0);  // face diagonal inside (plane k = 1)
  EXPECT_DOUBLE_EQ(stiffness(0, 4), 10.0);    // face diagonal on the bottom face
  EXPECT_DOUBLE_EQ(stiffness(0, 13), 15.0);   // space diagonal
  const std::string base =
      "bodies: [{name: b, type: cube, cells: [2, 2, 2], size: [0.2, 0.2, 0.2], ";
  EXPECT_NE(test::scene_error(base + "youngs_modulus: 1000, density: 500, poisson_ratio: 0.45}]")
                .find("inline.yaml:1: bodies[0].poisson_ratio: a cube lattice (edges, face and "
                      "space diagonals) can only represent a Poisson's ratio of 1/4 (Cauchy "
                      "relation), got 0.45"),
            std::string::npos);
  EXPECT_NE(test::scene_error(base + "youngs_modulus: -3, density: 500}]")
                .find("bodies[0].youngs_modulus: must be > 0 Pa, got -3"),
            std::string::npos);
  EXPECT_NE(test::scene_error(base + "youngs_modulus: 1000, stiffness: 10, density: 500}]")
                .find("bodies[0].stiffness: give either a material (youngs_modulus) or a "
                      "stiffness, not both"),
            std::string::npos);
  EXPECT_NE(test::scene_error(base + "youngs_modulus: 1000, density: 500, mass: 1}]")
                .find("bodies[0].density: give either density or mass"),
            std::string::npos);
  EXPECT_NE(test::scene_error("bodies: [{name: b, type: cube, cells: [2, 2, 1], size: [0.2, 0.2, "
                              "0.2], youngs_modulus: 1000, density: 500}]")
                .find("bodies[0].size: a material cube needs cubic cells: size/cells = [0.1, 0.1, "
                      "0.2] m"),
            std::string::npos);
}

TEST(Replay, SameCommandsGiveTheSameHash) {
  const char* scene = R"(
environment_damping: 0.5
bodies: [{name: c, type: cloth, rows: 8, cols: 8, mass: 0.05, stiffness: 100, damping: 0.01,
          pinned: [0, 7]}])";
  auto session = [&](bool variant) {
    World w(model_from_yaml(scene));
    w.step_n(100);
    w.grab("c", 60, Eigen::Vector3d(0.5, 0.5, 0.2));
    w.step_n(100);
    w.release("c", 60);
    w.cut("c", {variant ? 27 : 28}, nullptr);
    w.step_n(100);
    return w.state_hash();
  };
  EXPECT_EQ(session(false), session(false));
  EXPECT_NE(session(false), session(true));
}

}  // namespace
}  // namespace mass_spring_sim
