// Small helpers shared by the core tests: scenes written inline as YAML.
#pragma once

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>
#include <string>

#include "mass_spring_sim/core/scene.h"
#include "mass_spring_sim/core/world.h"

namespace mass_spring_sim {
namespace test {

inline Model model_from_yaml(const std::string& yaml) {
  return build_model(parse_scene(yaml, "inline.yaml"));
}

// What a scripted run does to body `body` (fast path tests): after 37 steps (a count that leaves
// the next batches short of a check) cut `cut`, grab node `grabbed` and move it by `grab_move`,
// pin node `pinned` and move it by `pin_move`; after 100 more, move the grab by `grab_move_2`;
// then 163 steps, 300 in all.
struct Script {
  std::string body;
  std::vector<int> cut;
  int grabbed = 0, pinned = 0;
  Eigen::Vector3d grab_move, pin_move, grab_move_2;
};

// A world of `scene` after the script on `threads` threads, in batches (World::step_n) or one
// step() at a time.
inline World scripted_run(const std::string& scene, const Script& script, int threads,
                          bool batches) {
  World w(model_from_yaml(scene));
  EXPECT_TRUE(w.set_threads(threads));
  EXPECT_TRUE(w.fast_path_active());
  const auto advance = [&](int n) {
    if (batches) {
      EXPECT_EQ(w.step_n(n), n);
    } else {
      for (int k = 0; k < n; ++k) EXPECT_TRUE(w.step());
    }
  };
  advance(37);
  int removed = 0;
  EXPECT_TRUE(w.cut(script.body, script.cut, &removed));
  const int g = script.grabbed, p = script.pinned;
  EXPECT_TRUE(w.grab(script.body, g, w.state().x.col(g) + script.grab_move));
  EXPECT_TRUE(w.pin(script.body, {p}, true, {w.state().x.col(p) + script.pin_move}));
  advance(100);
  EXPECT_TRUE(w.grab(script.body, g, w.state().x.col(g) + script.grab_move_2));
  advance(163);
  EXPECT_TRUE(w.fast_path_active());
  return w;
}

// The message of the SceneError that `yaml` raises, or "" if it loads.
inline std::string scene_error(const std::string& yaml) {
  try {
    model_from_yaml(yaml);
  } catch (const SceneError& e) {
    return e.what();
  }
  return "";
}

// Dense stiffness matrix of the free degrees of freedom with the geometric (tension) term:
// K_s = k e e^T + k (1 - l0 / l)(I - e e^T), and omega_max^2 = max eig of M^-1/2 K M^-1/2.
inline double dense_omega_max(const Springs& s, const std::vector<double>& mass,
                       const std::vector<std::uint8_t>& fixed, const Matrix3Xd& x) {
  const int n = static_cast<int>(mass.size());
  Eigen::MatrixXd K = Eigen::MatrixXd::Zero(3 * n, 3 * n);
  for (int k = 0; k < s.size(); ++k) {
    const int a = s.i[k], b = s.j[k];
    const Eigen::Vector3d r = x.col(a) - x.col(b);
    const double l = r.norm();
    const Eigen::Vector3d e = r / l;
    const Eigen::Matrix3d P = e * e.transpose();
    const Eigen::Matrix3d Ks = s.stiffness[k] * P + s.stiffness[k] * (1.0 - s.rest_length[k] / l) *
                                                        (Eigen::Matrix3d::Identity() - P);
    K.block<3, 3>(3 * a, 3 * a) += Ks;
    K.block<3, 3>(3 * b, 3 * b) += Ks;
    K.block<3, 3>(3 * a, 3 * b) -= Ks;
    K.block<3, 3>(3 * b, 3 * a) -= Ks;
  }
  std::vector<int> dofs;
  for (int i = 0; i < n; ++i)
    if (!fixed[i])
      for (int c = 0; c < 3; ++c) dofs.push_back(3 * i + c);
  if (dofs.empty()) return 0.0;
  Eigen::MatrixXd A(dofs.size(), dofs.size());
  for (std::size_t p = 0; p < dofs.size(); ++p)
    for (std::size_t q = 0; q < dofs.size(); ++q)
      A(p, q) = K(dofs[p], dofs[q]) / std::sqrt(mass[dofs[p] / 3] * mass[dofs[q] / 3]);
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(A);
  return std::sqrt(std::max(0.0, eig.eigenvalues().maxCoeff()));
}

// Compression between two frictionless plane obstacles normal to `axis`, named "table" (at the
// body's low face) and "plate" (at its high face, `length` away): the plate moves in by
// strain * length, and at rest the load on the nodes of the high face over `area`, divided by
// the strain, is the effective Young's modulus; the bulge along the next axis over the strain
// is the effective Poisson's ratio.
struct Compression {
  double youngs_modulus_pa = 0.0;
  double poisson_ratio = 0.0;
  double residual_speed_m_per_s = 0.0;  // max |v| at the end: ~0 at rest
};
inline Compression compression_test(World& w, int axis, double length, double area,
                                    double strain = 0.01) {
  const int side = (axis + 1) % 3;
  const Matrix3Xd& x0 = w.model().initial_positions;
  const double low = x0.row(axis).minCoeff();
  Eigen::Vector3d push = Eigen::Vector3d::Zero();
  push[axis] = -strain * length;
  w.set_obstacle_pose("plate", Eigen::Isometry3d(Eigen::Translation3d(push)));
  w.step_n(static_cast<int>(2.0 / w.time_step_s()));
  std::vector<int> face;
  for (int n = 0; n < w.model().node_count(); ++n) {
    if (x0(axis, n) > low + length - 1e-9 * length) face.push_back(n);
  }
  Eigen::Vector3d f = Eigen::Vector3d::Zero();
  w.group_load(w.model().bodies[0].name, face, &f, nullptr, nullptr);
  const Matrix3Xd& x = w.state().x;
  const double axial = (length - (x.row(axis).maxCoeff() - x.row(axis).minCoeff())) / length;
  const double width0 = x0.row(side).maxCoeff() - x0.row(side).minCoeff();
  const double lateral = (x.row(side).maxCoeff() - x.row(side).minCoeff() - width0) / width0;
  Compression c;
  c.youngs_modulus_pa = f[axis] / area / axial;  // stress [Pa] over strain
  c.poisson_ratio = lateral / axial;
  c.residual_speed_m_per_s = w.state().v.cwiseAbs().maxCoeff();
  return c;
}

inline std::string source_path(const std::string& relative) {
  return std::string(MSS_SOURCE_DIR) + "/" + relative;
}

}  // namespace test
}  // namespace mass_spring_sim
