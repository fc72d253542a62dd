// Materials of volumetric bodies: damping matched to the lowest mode (damping_ratio); node
// masses lumped by volume (area) and what they do to the modes (Lumping.*); mesh bodies (OBJ
// surfaces, TetGen tetrahedra). The compression test of a material cube is in
// test_surgical.cpp (Materials.Cube*).
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "modes.h"
#include "test_util.h"

namespace mass_spring_sim {
namespace {

using test::model_from_yaml;

// Dense K and M over the free degrees of freedom at the initial positions (no geometric term:
// the shipped bodies start at rest length), for an answer independent of modes.cpp.
struct Dense {
  Eigen::MatrixXd K, M;
  std::vector<int> node_of_dof;
};
Dense dense_system(const Model& m) {
  std::vector<int> index(m.node_count(), -1);
  Dense d;
  for (int n = 0; n < m.node_count(); ++n) {
    if (m.initially_pinned[n]) continue;
    index[n] = static_cast<int>(d.node_of_dof.size());
    for (int c = 0; c < 3; ++c) d.node_of_dof.push_back(n);
  }
  const int dofs = static_cast<int>(d.node_of_dof.size());
  d.K = Eigen::MatrixXd::Zero(dofs, dofs);
  d.M = Eigen::MatrixXd::Zero(dofs, dofs);
  for (int k = 0; k < dofs; ++k) d.M(k, k) = m.mass[d.node_of_dof[k]];
  for (int s = 0; s < m.spring_count(); ++s) {
    const int a = m.springs.i[s], b = m.springs.j[s];
    const Eigen::Vector3d e =
        (m.initial_positions.col(a) - m.initial_positions.col(b)).normalized();
    const Eigen::Matrix3d ks = m.springs.stiffness[s] * e * e.transpose();
    if (index[a] >= 0) d.K.block<3, 3>(index[a], index[a]) += ks;
    if (index[b] >= 0) d.K.block<3, 3>(index[b], index[b]) += ks;
    if (index[a] >= 0 && index[b] >= 0) {
      d.K.block<3, 3>(index[a], index[b]) -= ks;
      d.K.block<3, 3>(index[b], index[a]) -= ks;
    }
  }
  return d;
}

// Free vibration after a release: the modal amplitude of the lowest (possibly repeated) mode,
// q(t) = sum_k q_k(0) q_k(t) with q_k = phi_k^T M (x - x_0) over the eigenvectors phi_k of its
// eigenvalue, decays as exp(-zeta omega_1 t) cos(omega_d t); the logarithmic decrement between
// its peaks gives zeta, their spacing omega_d.
struct Decay {
  double zeta;
  double omega_d;
  int peaks;
};
Decay measure_decay(World& w, const Dense& d, double lambda1) {
  Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::MatrixXd> eig(d.K, d.M);
  std::vector<Eigen::VectorXd> phi;
  for (int k = 0; k < eig.eigenvalues().size(); ++k) {
    if (std::abs(eig.eigenvalues()[k] - lambda1) < 1e-6 * lambda1)
      phi.push_back(eig.eigenvectors().col(k));
  }
  EXPECT_FALSE(phi.empty());
  const Model& m = w.model();
  auto modal = [&]() {
    Eigen::VectorXd q(phi.size());
    for (std::size_t k = 0; k < phi.size(); ++k) {
      double s = 0.0;
      for (int i = 0; i < static_cast<int>(d.node_of_dof.size()); ++i) {
        const int n = d.node_of_dof[i];
        s += phi[k][i] * d.M(i, i) * (w.state().x(i % 3, n) - m.initial_positions(i % 3, n));
      }
      q[k] = s;
    }
    return q;
  };
  const Eigen::VectorXd q0 = modal();
  std::vector<double> t, q;
  const int steps = static_cast<int>(3.0 / w.time_step_s());
  for (int n = 0; n < steps; ++n) {
    EXPECT_TRUE(w.step());
    t.push_back(w.state().time_s);
    q.push_back(q0.dot(modal()));
  }
  std::vector<int> peak;
  for (std::size_t k = 1; k + 1 < q.size(); ++k) {
    if (q[k] > 0.0 && q[k] >= q[k - 1] && q[k] > q[k + 1]) peak.push_back(static_cast<int>(k));
  }
  Decay out{0.0, 0.0, static_cast<int>(peak.size())};
  if (peak.size() < 3) return out;
  // Skip the first peak (the higher modes, damped faster, are still ringing out in the others'
  // coordinates only through the small nonlinearity, but the release transient is over by then).
  const int a = peak[1], b = peak.back();
  const int cycles = static_cast<int>(peak.size()) - 2;
  const double delta = std::log(q[a] / q[b]) / cycles;  // logarithmic decrement per cycle
  out.zeta = delta / std::sqrt(4.0 * M_PI * M_PI + delta * delta);
  out.omega_d = 2.0 * M_PI * cycles / (t[b] - t[a]);
  return out;
}

TEST(Materials, DampingRatioOfTheLowestModeAsRequested) {
  // A material column pinned at its base (the 9 nodes of k = 0); its top corner is pulled 1 mm
  // sideways and let go. With and without environment damping, the lowest mode must decay with
  // the requested ratio.
  for (const double c : {0.0, 0.5}) {
    for (const double zeta : {0.05, 0.1}) {
      std::ostringstream yaml;
      yaml << "gravity: [0, 0, 0]\nenvironment_damping: " << c << "\n"
           << "bodies: [{name: col, type: cube, cells: [2, 2, 4], size: [0.05, 0.05, 0.1],\n"
           << "          youngs_modulus: 1.0e4, density: 1000, damping_ratio: " << zeta << ",\n"
           << "          pinned: [0, 1, 2, 3, 4, 5, 6, 7, 8]}]\n";
      World w(model_from_yaml(yaml.str()));
      const double w1 = w.model().bodies[0].lowest_omega_rad_per_s;
      const Dense d = dense_system(w.model());
      Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::MatrixXd> eig(d.K, d.M);
      EXPECT_NEAR(std::sqrt(eig.eigenvalues()[0]) / w1, 1.0, 1e-8);  // modes.cpp agrees
      // d_s = beta k_s with beta = (2 zeta - c / omega_1) / omega_1.
      const double beta = (2.0 * zeta - c / w1) / w1;
      EXPECT_NEAR(w.model().springs.damping[0] / w.model().springs.stiffness[0], beta, 1e-12);
      const int top = w.model().node_count() - 1;
      ASSERT_TRUE(w.grab("col", top, w.state().x.col(top) + Eigen::Vector3d(0.001, 0, 0)));
      w.step_n(static_cast<int>(0.5 / w.time_step_s()));
      ASSERT_TRUE(w.release("col", top));
      const Decay decay = measure_decay(w, d, w1 * w1);
      ASSERT_GE(decay.peaks, 4) << "c " << c << " zeta " << zeta;
      std::printf("damping_ratio %.2f, environment_damping %.1f: measured zeta %.4f, omega_d / "
                  "omega_1 sqrt(1 - zeta^2) = %.4f\n",
                  zeta, c, decay.zeta, decay.omega_d / (w1 * std::sqrt(1.0 - zeta * zeta)));
      EXPECT_NEAR(decay.zeta / zeta, 1.0, 0.10) << "c " << c << " measured " << decay.zeta;
      EXPECT_NEAR(decay.omega_d / (w1 * std::sqrt(1.0 - zeta * zeta)), 1.0, 0.02);
    }
  }
}

TEST(Materials, LowestModeOfAFreeBodyDeflatesItsRigidMotions) {
  // Free: six rigid motions; pinned at one node: three rotations; at a face: none.
  const std::string cube = "bodies: [{name: b, type: cube, cells: [2, 2, 2], size: [0.1, 0.1, "
                           "0.1], youngs_modulus: 1.0e4, density: 1000";
  const Model free_body = model_from_yaml(cube + "}]");
  const LowestMode m0 = lowest_elastic_mode(free_body, 0);
  ASSERT_TRUE(m0.ok) << m0.error;
  EXPECT_EQ(m0.rigid_modes, 6);
  const Dense d = dense_system(free_body);
  Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::MatrixXd> eig(d.K, d.M);
  // The dense spectrum starts with six zeros (to round-off); the seventh is omega_1^2.
  EXPECT_LT(eig.eigenvalues()[5], 1e-9 * eig.eigenvalues()[6]);
  EXPECT_NEAR(std::sqrt(eig.eigenvalues()[6]) / m0.omega_rad_per_s, 1.0, 1e-8);
  EXPECT_EQ(lowest_elastic_mode(model_from_yaml(cube + ", pinned: [0]}]"), 0).rigid_modes, 3);
  EXPECT_EQ(
      lowest_elastic_mode(model_from_yaml(cube + ", pinned: [0, 1, 2, 3, 4, 5, 6, 7, 8]}]"), 0)
          .rigid_modes,
      0);
}

TEST(Materials, DampingRatioErrors) {
  const std::string cube = "bodies: [{name: b, type: cube, cells: [2, 2, 2], size: [0.1, 0.1, "
                           "0.1], youngs_modulus: 1.0e4, density: 1000, ";
  EXPECT_NE(test::scene_error(cube + "damping_ratio: -0.1}]")
                .find("inline.yaml:1: bodies[0].damping_ratio: must be >= 0 and <= 1, got -0.1"),
            std::string::npos);
  EXPECT_NE(test::scene_error(cube + "damping_ratio: .nan}]")
                .find("bodies[0].damping_ratio: must be >= 0 and <= 1, got nan"),
            std::string::npos);
  EXPECT_NE(test::scene_error(cube + "damping_ratio: 0.1, damping: 0.2}]")
                .find("bodies[0].damping_ratio: give either damping_ratio or damping (N*s/m), "
                      "not both, got damping 0.2"),
            std::string::npos);
  EXPECT_NE(test::scene_error("environment_damping: 1000\n" + cube + "damping_ratio: 0.1}]")
                .find("bodies[0].damping_ratio: environment_damping 1000 1/s alone gives the "
                      "lowest mode"),
            std::string::npos);
  // The mode solve is limited in size (SceneLimits::max_modal_nodes).
  SceneLimits limits;
  limits.max_modal_nodes = 20;
  try {
    build_model(parse_scene(cube + "damping_ratio: 0.1}]", "inline.yaml"), limits);
    ADD_FAILURE() << "a 27-node body over a limit of 20 loaded";
  } catch (const SceneError& e) {
    EXPECT_NE(std::string(e.what()).find("bodies[0].damping_ratio: needs a body of at most 20 free "
                                         "nodes (its lowest mode is solved for at load), got 27"),
              std::string::npos)
        << e.what();
  }
  // A flat cloth bends freely: it has no lowest elastic mode to match.
  EXPECT_NE(test::scene_error("bodies: [{name: c, type: cloth, rows: 4, cols: 4, mass: 0.1, "
                              "stiffness: 10, damping_ratio: 0.1}]")
                .find("bodies[0].damping_ratio: the body deforms without any restoring force "
                      "besides rigid motion (a mechanism"),
            std::string::npos);
}

// --- lumping ------------------------------------------------------------------------------

// Node masses of material bodies: with a density, a cube's node gets rho V_cell / 8 from each
// adjacent cell, a cloth's rho t A_cell / 4 (builders.cpp, material_cube, material_cloth).
TEST(Lumping, MaterialNodesWeighTheirShareOfTheVolume) {
  // 3 x 2 x 4 cells of h = 0.1 m (4 x 3 x 5 nodes), rho = 500: V_cell = 1e-3 m^3.
  const Model cube = model_from_yaml(
      "bodies: [{name: b, type: cube, cells: [3, 2, 4], size: [0.3, 0.2, 0.4], "
      "youngs_modulus: 1000, density: 500}]");
  auto node = [](int i, int j, int k) { return (k * 3 + j) * 4 + i; };
  EXPECT_DOUBLE_EQ(cube.mass[node(0, 0, 0)], 500 * 1e-3 / 8);  // corner: 1 cell
  EXPECT_DOUBLE_EQ(cube.mass[node(3, 2, 4)], 500 * 1e-3 / 8);  // the opposite corner
  EXPECT_DOUBLE_EQ(cube.mass[node(1, 0, 0)], 500 * 1e-3 / 4);  // on a block edge: 2 cells
  EXPECT_DOUBLE_EQ(cube.mass[node(0, 2, 3)], 500 * 1e-3 / 4);
  EXPECT_DOUBLE_EQ(cube.mass[node(1, 1, 0)], 500 * 1e-3 / 2);  // on a face: 4 cells
  EXPECT_DOUBLE_EQ(cube.mass[node(3, 1, 2)], 500 * 1e-3 / 2);
  EXPECT_DOUBLE_EQ(cube.mass[node(1, 1, 1)], 500 * 1e-3);      // inside: 8 cells
  EXPECT_DOUBLE_EQ(cube.mass[node(2, 1, 3)], 500 * 1e-3);
  double total = 0.0;
  for (double m : cube.mass) total += m;
  EXPECT_NEAR(total, 500 * 0.3 * 0.2 * 0.4, 1e-15);  // density * volume
  for (int n = 0; n < cube.node_count(); ++n) EXPECT_EQ(cube.inv_mass[n], 1.0 / cube.mass[n]);

  // Cloth, 4 rows x 5 cols of h = 0.1 m, t = 2 mm, rho = 1000: A_cell = 0.01 m^2, rho t A_cell
  // = 0.02 kg.
  const Model cloth = model_from_yaml(
      "bodies: [{name: c, type: cloth, rows: 4, cols: 5, size: [0.4, 0.3], youngs_modulus: 1e5, "
      "thickness: 0.002, density: 1000}]");
  EXPECT_DOUBLE_EQ(cloth.mass[0], 0.02 / 4);   // corner (0, 0): 1 cell
  EXPECT_DOUBLE_EQ(cloth.mass[19], 0.02 / 4);  // corner (3, 4)
  EXPECT_DOUBLE_EQ(cloth.mass[2], 0.02 / 2);   // border (0, 2): 2 cells
  EXPECT_DOUBLE_EQ(cloth.mass[10], 0.02 / 2);  // border (2, 0)
  EXPECT_DOUBLE_EQ(cloth.mass[7], 0.02);       // inside (1, 2): 4 cells
  double cloth_total = 0.0;
  for (double m : cloth.mass) cloth_total += m;
  EXPECT_NEAR(cloth_total, 1000 * 0.002 * 0.4 * 0.3, 1e-15);  // density * t * area

  // A material body given `mass` (no density) and a body of raw springs keep even masses.
  const Model by_mass = model_from_yaml(
      "bodies: [{name: b, type: cube, cells: [3, 2, 4], size: [0.3, 0.2, 0.4], "
      "youngs_modulus: 1000, mass: 6}]");
  for (double m : by_mass.mass) EXPECT_DOUBLE_EQ(m, 6.0 / 60);
  const Model raw = model_from_yaml(
      "bodies: [{name: c, type: cloth, rows: 4, cols: 5, node_mass: 0.01, stiffness: 10}]");
  for (double m : raw.mass) EXPECT_EQ(m, 0.01);
  // A density needs a material to give the springs: without one it is refused, not ignored.
  EXPECT_NE(test::scene_error("bodies: [{name: c, type: cloth, rows: 4, cols: 5, mass: 1, "
                              "stiffness: 10, density: 1000}]")
                .find("inline.yaml:1: bodies[0].density: needs a material (youngs_modulus), or "
                      "give mass"),
            std::string::npos);
  EXPECT_NE(test::scene_error("bodies: [{name: b, type: cube, cells: [2, 2, 2], stiffness: 10, "
                              "density: 1000}]")
                .find("inline.yaml:1: bodies[0].density: needs a material (youngs_modulus), or "
                      "give mass"),
            std::string::npos);
}

// The same model with the mass spread evenly over the nodes, as the builder did before volume
// lumping (the springs unchanged).
Model evenly_lumped(Model m) {
  double total = 0.0;
  for (double v : m.mass) total += v;
  for (int n = 0; n < m.node_count(); ++n) {
    m.mass[n] = total / m.node_count();
    m.inv_mass[n] = 1.0 / m.mass[n];
  }
  return m;
}

TEST(Lumping, FreeCubeLowestFrequencyConvergesAtSecondOrder) {
  // A free material cube of side L = 0.1 m, E = 1e4 Pa, rho = 1000 kg/m^3, on n^3 cells, n = 4,
  // 8, 16 (h = L / n): the lowest non-zero omega_1 (modes.cpp, sparse, the six rigid motions
  // deflated; 16^3 is 14 739 degrees of freedom) in units of sqrt(E/rho) / L. The lattice's
  // stiffness is shared cell by cell, as a finite element's, which leads us to expect O(h^2)
  // once the masses are shared the same way. Observed order from three meshes halving h:
  // p = log2((w_4 - w_8) / (w_8 - w_16)), and Richardson's limit w_inf = w_16 + (w_16 - w_8) /
  // (2^p - 1), whose error we take as its distance to the limit with p = 2 exactly.
  // Lumped evenly, the surface nodes hold about 6 / n of the mass instead of their 3 / n: an
  // excess proportional to h, so an O(h) error, still short of its asymptote at these n. Its
  // three values are fitted with a + b h + c h^2, and a must agree with w_inf: both lumpings
  // share the springs and agree as h -> 0, so the same limit is the check of the measurement.
  const double L = 0.1, E = 1.0e4, rho = 1000.0;
  const double unit = std::sqrt(E / rho) / L;
  double volume[3], even[3];
  const int cells[3] = {4, 8, 16};
  for (int r = 0; r < 3; ++r) {
    std::ostringstream yaml;
    yaml << "bodies: [{name: b, type: cube, cells: [" << cells[r] << ", " << cells[r] << ", "
         << cells[r] << "], size: [" << L << ", " << L << ", " << L << "], youngs_modulus: " << E
         << ", density: " << rho << "}]";
    const Model m = model_from_yaml(yaml.str());
    const LowestMode v = lowest_elastic_mode(m, 0);
    const LowestMode u = lowest_elastic_mode(evenly_lumped(m), 0);
    ASSERT_TRUE(v.ok && u.ok) << v.error << u.error;
    EXPECT_EQ(v.rigid_modes, 6);
    volume[r] = v.omega_rad_per_s / unit;
    even[r] = u.omega_rad_per_s / unit;
    std::printf("free cube %2d^3 cells: omega_1 L / sqrt(E/rho) = %.6f by volume, %.6f evenly\n",
                cells[r], volume[r], even[r]);
  }
  const double p_volume = std::log2((volume[0] - volume[1]) / (volume[1] - volume[2]));
  const double p_even = std::log2((even[0] - even[1]) / (even[1] - even[2]));
  const double w_inf = volume[2] + (volume[2] - volume[1]) / (std::exp2(p_volume) - 1.0);
  const double w_inf_error = std::abs(volume[2] + (volume[2] - volume[1]) / 3.0 - w_inf);
  // a + b h + c h^2 through the three even values (h = 1/4, 1/8, 1/16 of L): with
  // d1 = w_8 - w_4 and d2 = w_16 - w_8, c = (2 d2 - d1) / (3/128), b = -(d1 + 3/64 c) * 8.
  const double d1 = even[1] - even[0], d2 = even[2] - even[1];
  const double c = (2.0 * d2 - d1) / (3.0 / 128.0);
  const double b = -(d1 + 3.0 / 64.0 * c) * 8.0;
  const double a = even[2] - b / 16.0 - c / 256.0;
  // Rates against the limit: log2(e_n / e_2n), e_n = |w_n / w_inf - 1|.
  auto rate = [w_inf](const double* w, int r) {
    return std::log2(std::abs(w[r] - w_inf) / std::abs(w[r + 1] - w_inf));
  };
  std::printf("by volume: observed order %.3f, limit %.6f +- %.1g; errors %.2g, %.2g, %.2g\n",
              p_volume, w_inf, w_inf_error, volume[0] / w_inf - 1, volume[1] / w_inf - 1,
              volume[2] / w_inf - 1);
  std::printf("evenly: three-value order %.3f; rates against the limit %.3f (4 to 8), %.3f (8 to "
              "16); errors %.2g, %.2g, %.2g; fitted limit a = %.6f\n",
              p_even, rate(even, 0), rate(even, 1), even[0] / w_inf - 1, even[1] / w_inf - 1,
              even[2] / w_inf - 1, a);
  EXPECT_GE(p_volume, 1.7);  // second order
  EXPECT_GE(rate(volume, 0), 1.7);
  EXPECT_GE(rate(volume, 1), 1.7);
  EXPECT_LT(w_inf_error, 1e-3 * w_inf);
  EXPECT_LT(rate(even, 1), 1.3);  // first order at best
  EXPECT_NEAR(a / w_inf, 1.0, 3e-3);
}

// The first axial mode of a column pinned at its base, along z: of the modes, the one whose
// motion is most an even translation along z (largest effective mass in z,
// (phi^T M e_z)^2 / (phi^T M phi)); its omega, that effective mass as a fraction of the
// body's mass `total` (pinned nodes included, as the bar's rho A L), and the share of
// phi^T M phi in x and y.
struct AxialMode {
  double omega = 0.0, z_mass_fraction = 0.0, lateral_share = 1.0;
  int index = -1;
  bool monotonic = false;  // phi_z grows from base to top in every line of nodes along z
};
AxialMode axial_mode(const Dense& d, double total, int nodes_across) {
  // Dense K phi = lambda M phi: eigenvalues ascending, M-orthonormal eigenvectors.
  const Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::MatrixXd> eig(d.K, d.M);
  const int dofs = static_cast<int>(d.node_of_dof.size());
  AxialMode best;
  for (int q = 0; q < dofs; ++q) {
    const Eigen::VectorXd phi = eig.eigenvectors().col(q);
    double mz = 0.0, mm = 0.0, lateral = 0.0;
    for (int k = 0; k < dofs; ++k) {
      mm += d.M(k, k) * phi[k] * phi[k];
      if (k % 3 == 2) mz += d.M(k, k) * phi[k];
      if (k % 3 != 2) lateral += d.M(k, k) * phi[k] * phi[k];
    }
    const double fraction = mz * mz / mm / total;
    if (fraction > best.z_mass_fraction) {
      best.omega = std::sqrt(eig.eigenvalues()[q]);
      best.z_mass_fraction = fraction;
      best.lateral_share = lateral / mm;
      best.index = q;
    }
  }
  // Shape: dofs run node by node, plane by plane (the base plane pinned); phi_z of the node
  // above a node is further from 0 with the same sign (no node of the axial wave).
  const Eigen::VectorXd phi = eig.eigenvectors().col(best.index);
  const double sign = phi[dofs - 1] > 0 ? 1.0 : -1.0;
  best.monotonic = true;
  for (int k = 2; k < dofs; k += 3) {
    const double below = k < 3 * nodes_across ? 0.0 : sign * phi[k - 3 * nodes_across];
    if (!(sign * phi[k] > below)) best.monotonic = false;
  }
  return best;
}

TEST(Lumping, SlenderColumnFirstAxialModeIsTheBars) {
  // A column of 2 x 2 cells across and n along, h = 5 mm, pinned at its base (the 9 nodes of
  // k = 0), E = 1e4 Pa, rho = 1000 kg/m^3. Its first axial mode is that of a fixed-free bar,
  // omega = (pi / 2L) sqrt(E / rho): the lattice is an isotropic solid of modulus E and
  // nu = 1/4 (material_cube), and a bar whose sides are free carries uniaxial stress, of
  // modulus E (not the constrained modulus (1 - nu) E / ((1 + nu)(1 - 2 nu)) = 6/5 E of a
  // confined column). What is left: the lateral inertia of the Poisson contraction
  // (Rayleigh-Love: -nu^2 pi^2 r_g^2 / (8 L^2) relative, r_g^2 = W^2 / 6 for a square of side
  // W: -2e-4 at W / L = 1/8), the lattice's dispersion (-(pi h / 2L)^2 / 24: -4e-4 at 16 cells)
  // and, the largest, the pinned base, which stops the contraction at the root and stiffens
  // the column by a part in W / L (measured: +0.47 % at W / L = 1/8, +0.25 % at 1/16).
  // Lumped evenly the end planes weigh as the inner ones (the free tip's 1/17 of the mass
  // instead of 1/32 at 16 cells), which lowers omega and happens to offset part of the base's
  // excess; its effective mass in z is then 0.78 of the mass, which the check below refuses.
  // Identified by its shape: the mode with the largest effective mass in z, which for the bar
  // is 8 / pi^2 of the mass, with phi_z growing from base to top. Below it lie the two
  // bending modes and torsion.
  const double h = 0.005, E = 1.0e4, rho = 1000.0;
  for (const int n : {16, 32}) {
    const double L = n * h;
    std::ostringstream yaml;
    yaml << "bodies: [{name: col, type: cube, cells: [2, 2, " << n << "], size: [" << 2 * h
         << ", " << 2 * h << ", " << L << "], youngs_modulus: " << E << ", density: " << rho
         << ", pinned: [0, 1, 2, 3, 4, 5, 6, 7, 8]}]";
    const Model m = model_from_yaml(yaml.str());
    const double bar = M_PI / (2.0 * L) * std::sqrt(E / rho);
    const AxialMode v = axial_mode(dense_system(m), rho * L * 4 * h * h, 9);
    const AxialMode u = axial_mode(dense_system(evenly_lumped(m)), rho * L * 4 * h * h, 9);
    std::printf("column 2 x 2 x %d: first axial mode (mode %d) omega / bar's = %.5f by volume, "
                "%.5f evenly (mode %d); effective mass in z %.4f of the mass (8/pi^2 = %.4f), "
                "lateral share %.2g\n",
                n, v.index, v.omega / bar, u.omega / bar, u.index, v.z_mass_fraction,
                8.0 / (M_PI * M_PI), v.lateral_share);
    EXPECT_TRUE(v.monotonic);
    EXPECT_GE(v.index, 3);  // two bending modes and torsion first
    EXPECT_NEAR(v.z_mass_fraction, 8.0 / (M_PI * M_PI), 0.02);
    EXPECT_LT(v.lateral_share, 0.05);
    EXPECT_NEAR(v.omega / bar, 1.0, 0.01);
  }
}

// --- meshes ------------------------------------------------------------------------------

// A scene whose mesh paths are relative to `directory` (the shipped meshes by default).
Model mesh_model(const std::string& yaml, const std::string& directory = "",
                 const SceneLimits& limits = SceneLimits{}) {
  Scene s = parse_scene(yaml, "inline.yaml");
  s.directory = directory.empty() ? test::source_path("config/meshes") : directory;
  return build_model(s, limits);
}
std::string mesh_error(const std::string& yaml, const std::string& directory = "",
                       const SceneLimits& limits = SceneLimits{}) {
  try {
    mesh_model(yaml, directory, limits);
  } catch (const SceneError& e) {
    return e.what();
  }
  return "";
}
int count_family(const Model& m, SpringFamily f) {
  return static_cast<int>(std::count(m.springs.family.begin(), m.springs.family.end(), f));
}

TEST(Meshes, ObjSurfacesGiveOneSpringPerEdgeAndBendingAcrossEdges) {
  // Icosphere (scripts/make_meshes.py): 42 vertices, 80 triangles, closed, so E = 3F/2 = 120
  // edges, each shared by two triangles: 120 bending pairs.
  const Model ico = mesh_model(
      "bodies: [{name: organ, type: mesh, file: icosphere.obj, scale: 0.05, "
      "origin: [0, 0, 1], mass: 0.2, stiffness: 50, bend: {stiffness: 5}}]");
  EXPECT_EQ(ico.node_count(), 42);
  EXPECT_EQ(ico.spring_count(), 240);
  EXPECT_EQ(count_family(ico, SpringFamily::kEdge), 120);
  EXPECT_EQ(count_family(ico, SpringFamily::kBend), 120);
  EXPECT_EQ(static_cast<int>(ico.triangles.size()), 80);
  EXPECT_EQ(ico.bodies[0].type, BodyType::kMesh);
  double total = 0.0;
  for (double m : ico.mass) total += m;
  EXPECT_NEAR(total, 0.2, 1e-12);  // spread by area share
  for (int n = 0; n < 42; ++n) {  // scaled and moved
    EXPECT_NEAR((ico.initial_positions.col(n) - Eigen::Vector3d(0, 0, 1)).norm(), 0.05, 1e-9);
  }
  // Disc: 37 vertices, 54 triangles; V - E + F = 1 gives 90 edges, 18 on the border, so 72
  // interior edges and 72 bending pairs; without `bend`, none.
  const Model disc = mesh_model("bodies: [{name: d, type: mesh, file: disc.obj, node_mass: 0.01, "
                                "stiffness: 50, damping: 0.01, bend: {stiffness: 5}}]");
  EXPECT_EQ(disc.node_count(), 37);
  EXPECT_EQ(count_family(disc, SpringFamily::kEdge), 90);
  EXPECT_EQ(count_family(disc, SpringFamily::kBend), 72);
  EXPECT_EQ(static_cast<int>(disc.triangles.size()), 54);
  EXPECT_DOUBLE_EQ(disc.mass[5], 0.01);
  EXPECT_EQ(mesh_model("bodies: [{name: d, type: mesh, file: disc.obj, mass: 1, stiffness: 5}]")
                .spring_count(),
            90);
}

TEST(Meshes, TetrahedraGiveSpringsOnTheirEdgesAndTheBoundaryAsSurface) {
  // 6 x 4 x 2 cells of 5 tetrahedra: 7 * 5 * 3 = 105 nodes. Edges: 244 along the grid and one
  // diagonal on each of the 188 cell faces: 432. Surface: 88 squares of the block's faces, two
  // triangles each: 176.
  const Model block = mesh_model("bodies: [{name: tissue, type: mesh, file: tissue_block.node, "
                                 "youngs_modulus: 1.0e4, density: 1000}]");
  EXPECT_EQ(block.node_count(), 105);
  EXPECT_EQ(block.spring_count(), 432);
  EXPECT_EQ(static_cast<int>(block.triangles.size()), 176);
  double total = 0.0;
  for (double m : block.mass) total += m;
  EXPECT_NEAR(total, 1000 * 0.12 * 0.08 * 0.04, 1e-12);  // density * volume
  // Every boundary triangle faces out of the block.
  const Eigen::Vector3d centre(0.06, 0.04, 0.02);
  for (const auto& t : block.triangles) {
    const Eigen::Vector3d a = block.initial_positions.col(t[0]);
    const Eigen::Vector3d n = (block.initial_positions.col(t[1]) - a)
                                  .cross(block.initial_positions.col(t[2]) - a);
    EXPECT_GT(n.dot(a - centre), 0.0);
  }
  // The .ele file names the same mesh.
  EXPECT_EQ(mesh_model("bodies: [{name: t, type: mesh, file: tissue_block.ele, mass: 1, "
                       "stiffness: 10}]")
                .spring_count(),
            432);
}

TEST(Meshes, TetrahedralMaterialBlockInCompression) {
  // k_e = E sum V_T / l^2 (build_mesh). The shipped block's tetrahedra come in the few
  // orientations of a 5-tetrahedra split of cubic cells, not spread over all orientations: under
  // a uniform strain its cells have cubic symmetry, C11 = 4/3 E, C12 = C44 = 1/3 E (Cauchy-Born),
  // a modulus of 6/5 E and a Poisson's ratio of 1/5 along the axes. The cells alternate, so the
  // nodes are not all alike and relax away from the uniform strain: the measured modulus lies
  // below that bound (minimum potential energy) and above E (README, "Meshes").
  World w(mesh_model(R"(
gravity: [0, 0, 0]
environment_damping: 60
obstacles: [{name: table, type: plane, point: [0, 0, 0], normal: [1, 0, 0]},
            {name: plate, type: plane, point: [0.12, 0, 0], normal: [-1, 0, 0]}]
bodies: [{name: tissue, type: mesh, file: tissue_block.node, youngs_modulus: 1.0e4,
          poisson_ratio: 0.25, density: 1000}])"));
  const test::Compression c = test::compression_test(w, 0, 0.12, 0.08 * 0.04);
  EXPECT_LT(c.residual_speed_m_per_s, 1e-6);
  std::printf("tetrahedral block in compression: E_eff / E = %.4f, nu_eff = %.4f\n",
              c.youngs_modulus_pa / 1.0e4, c.poisson_ratio);
  EXPECT_LE(c.youngs_modulus_pa / 1.0e4, 1.2 + 1e-3);
  EXPECT_GE(c.youngs_modulus_pa / 1.0e4, 1.0);
  EXPECT_GT(c.poisson_ratio, 0.2 - 1e-3);
  EXPECT_LT(c.poisson_ratio, 0.25);
  // Material errors name the key.
  EXPECT_NE(
      mesh_error("bodies: [{name: t, type: mesh, file: tissue_block.node, youngs_modulus: 1e4,"
                 " density: 1000, poisson_ratio: 0.4}]")
          .find("bodies[0].poisson_ratio: a tetrahedral spring mesh can only represent a "
                "Poisson's ratio of 1/4"),
      std::string::npos);
  EXPECT_NE(mesh_error("bodies: [{name: d, type: mesh, file: disc.obj, youngs_modulus: 1e4, "
                       "density: 1000}]")
                .find("bodies[0].thickness: missing: a material surface mesh needs a thickness"),
            std::string::npos);
  // A surface with a material: k = E t sum A_T / l^2, sqrt(3)/4 E t for an equilateral triangle
  // inside a mesh (two triangles per edge: twice that).
  const Model disc = mesh_model(
      "bodies: [{name: d, type: mesh, file: disc.obj, youngs_modulus: 1e4,"
      " thickness: 0.001, density: 1000}]");
  EXPECT_GT(disc.springs.stiffness[0], 0.0);
}

// Writes `text` to a file in a fresh test directory and returns the directory.
std::string write_file(const std::string& name, const std::string& text) {
  const std::string dir = testing::TempDir();
  std::ofstream(dir + "/" + name) << text;
  return dir;
}

TEST(Meshes, BrokenFilesAreRefusedNamingTheFileAndLine) {
  auto obj_error = [](const std::string& text) {
    const std::string dir = write_file("mss_bad.obj", text);
    return mesh_error("bodies: [{name: m, type: mesh, file: mss_bad.obj, mass: 1, stiffness: 1}]",
                      dir);
  };
  EXPECT_EQ(obj_error("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n"),
            "inline.yaml:1: bodies[0].file: mss_bad.obj:4: face 1: vertex 4 out of range 1..3");
  EXPECT_EQ(obj_error("v 0 0 0\nv 1 0 zero\n"),
            "inline.yaml:1: bodies[0].file: mss_bad.obj:2: vertex 2: expected a finite number, got "
            "'zero'");
  EXPECT_EQ(obj_error("v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n"),
            "inline.yaml:1: bodies[0].file: mss_bad.obj:4: face 1: has zero area (collinear "
            "vertices)");
  EXPECT_EQ(obj_error("# header\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 5 5 5\nf 1 2 3\n"),
            "inline.yaml:1: bodies[0].file: mss_bad.obj:5: vertex 3 belongs to no face (it would "
            "have no mass)");
  EXPECT_EQ(obj_error("v 0 0 0\ncurv 0 1\n"),
            "inline.yaml:1: bodies[0].file: mss_bad.obj:2: unknown OBJ statement 'curv'");
  EXPECT_EQ(obj_error("v 0 0 0\n"),
            "inline.yaml:1: bodies[0].file: mss_bad.obj: no face (f) in the mesh file");
  // Negative (relative) indices and v/t/n forms are read.
  EXPECT_EQ(obj_error("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf -3/1 -2/1/1 -1//1\n"), "");

  auto tet_error = [](const std::string& node, const std::string& ele) {
    write_file("mss_bad.node", node);
    const std::string dir = write_file("mss_bad.ele", ele);
    return mesh_error("bodies: [{name: m, type: mesh, file: mss_bad.node, mass: 1, stiffness: 1}]",
                      dir);
  };
  const std::string nodes = "4 3 0 0\n1 0 0 0\n2 1 0 0\n3 0 1 0\n4 0 0 1\n";
  EXPECT_EQ(tet_error(nodes, "1 4 0\n1 1 2 3 4\n"), "");
  EXPECT_EQ(
      tet_error(nodes, "1 4 0\n1 1 2 3 5\n"),
      "inline.yaml:1: bodies[0].file: mss_bad.ele:2: tetrahedron 1: node 5 out of range 1..4");
  EXPECT_EQ(tet_error(nodes, "1 10 0\n"),
            "inline.yaml:1: bodies[0].file: mss_bad.ele:1: header: only 4-node tetrahedra are "
            "supported, got 10");
  EXPECT_EQ(tet_error(nodes, "2 4 0\n1 1 2 3 4\n"),
            "inline.yaml:1: bodies[0].file: mss_bad.ele:2: ends after 1 of 2 tetrahedra");
  EXPECT_EQ(tet_error(nodes, "1 4 0\n1 1 2 3 3\n"),
            "inline.yaml:1: bodies[0].file: mss_bad.ele:2: tetrahedron 1: has zero volume (flat or "
            "repeated nodes)");
  EXPECT_EQ(tet_error("4 2 0 0\n", "1 4 0\n1 1 2 3 4\n"),
            "inline.yaml:1: bodies[0].file: mss_bad.node:1: header: dimension must be 3, got 2");
  EXPECT_EQ(
      tet_error("# points\n4 3 0 0\n1 0 0 0\n2 1 0 0\n3 0 1 0\n5 0 0 1\n", "1 4 0\n1 1 2 3 4\n"),
      "inline.yaml:1: bodies[0].file: mss_bad.node:6: point numbered 5, expected 4");
  EXPECT_EQ(mesh_error("bodies: [{name: m, type: mesh, file: nothere.obj, mass: 1, stiffness: 1}]"),
            "inline.yaml:1: bodies[0].file: nothere.obj: cannot open mesh file (no such regular "
            "file)");
  for (const char* outside : {"/etc/hosts.obj", "../meshes/disc.obj", "a/../../disc.obj"}) {
    EXPECT_EQ(mesh_error(std::string("bodies: [{name: m, type: mesh, file: '") + outside +
                         "', mass: 1, stiffness: 1}]"),
              std::string("inline.yaml:1: bodies[0].file: must be a path inside the scene file's "
                          "directory (relative, without '..'), got '") + outside + "'");
  }
  EXPECT_EQ(mesh_error("bodies: [{name: m, type: mesh, file: mesh.stl, mass: 1, stiffness: 1}]"),
            "inline.yaml:1: bodies[0].file: expected a .obj, .node or .ele file, got 'mesh.stl'");
  EXPECT_EQ(mesh_error("bodies: [{name: m, type: mesh, file: disc.obj, mass: 1}]"),
            "inline.yaml:1: bodies[0].stiffness: missing (N/m, or a material: youngs_modulus)");
  EXPECT_EQ(
      mesh_error("bodies: [{name: m, type: mesh, file: tissue_block.node, mass: 1, stiffness: 1, "
                 "bend: {stiffness: 1}}]"),
      "inline.yaml:1: bodies[0].bend: bending springs are for surface meshes (.obj), not "
      "tetrahedra");
}

TEST(Meshes, MeshSizeCountsAgainstTheSceneLimits) {
  SceneLimits limits;
  limits.max_nodes = 100;  // the block has 105
  EXPECT_EQ(mesh_error("bodies: [{name: t, type: mesh, file: tissue_block.node, mass: 1, "
                       "stiffness: 1}]",
                       "", limits),
            "inline.yaml:1: bodies[0].file: tissue_block.node:3: header: 105 points, more than the "
            "scene limit 100");
  limits.max_nodes = 1000;
  limits.max_springs = 400;  // the block has 432 springs
  EXPECT_NE(mesh_error("bodies: [{name: t, type: mesh, file: tissue_block.node, mass: 1, "
                       "stiffness: 1}]",
                       "", limits)
                .find("bodies[0].file: scene too large: tissue_block.node gives 432 springs, limit "
                      "400 springs in a scene"),
            std::string::npos);
  // Counted with the bodies before it.
  limits.max_springs = 5000;
  limits.max_nodes = 140;
  EXPECT_NE(
      mesh_error("bodies: [{name: a, type: mesh, file: icosphere.obj, mass: 1, stiffness: 1},"
                 " {name: b, type: mesh, file: tissue_block.node, mass: 1, stiffness: 1}]",
                 "", limits)
          .find("bodies[1].file: tissue_block.node:3: header: 105 points, more than the scene "
                "limit 98"),
      std::string::npos);
}

TEST(Meshes, DampingRatioOnATetrahedralMesh) {
  // The block pinned at its base (the 35 nodes at z = 0) gets its lowest mode matched.
  std::ostringstream pins;
  for (int n = 0; n < 35; ++n) pins << (n ? ", " : "") << n;
  const Model m = mesh_model("bodies: [{name: t, type: mesh, file: tissue_block.node, "
                             "youngs_modulus: 1.0e4, density: 1000, damping_ratio: 0.1, pinned: [" +
                             pins.str() + "]}]");
  const Dense d = dense_system(m);
  Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::MatrixXd> eig(d.K, d.M);
  const double w1 = std::sqrt(eig.eigenvalues()[0]);
  EXPECT_NEAR(m.bodies[0].lowest_omega_rad_per_s / w1, 1.0, 1e-8);
  EXPECT_NEAR(m.springs.damping[7] / m.springs.stiffness[7], 2.0 * 0.1 / w1, 1e-12);
}

}  // namespace
}  // namespace mass_spring_sim
