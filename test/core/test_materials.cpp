// Materials of volumetric bodies: damping matched to the lowest mode (damping_ratio). The
// compression test of a material cube is in test_surgical.cpp (Materials.Cube*).
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "mass_spring_sim/core/modes.h"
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
    const Eigen::Vector3d e = (m.initial_positions.col(a) - m.initial_positions.col(b)).normalized();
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
    if (std::abs(eig.eigenvalues()[k] - lambda1) < 1e-6 * lambda1) phi.push_back(eig.eigenvectors().col(k));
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
  EXPECT_EQ(lowest_elastic_mode(model_from_yaml(cube + ", pinned: [0, 1, 2, 3, 4, 5, 6, 7, 8]}]"), 0)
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

}  // namespace
}  // namespace mass_spring_sim
