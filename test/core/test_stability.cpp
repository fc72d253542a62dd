// The critical time step (Eq. 9): the estimate is never optimistic, and is exact where the
// answer is known.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <random>
#include <sstream>

#include "stability.h"
#include "test_util.h"

namespace mass_spring_sim {
namespace {

using test::model_from_yaml;

TEST(CriticalStep, Formula) {
  EXPECT_DOUBLE_EQ(critical_time_step(100.0, 0.0), 0.02);
  EXPECT_NEAR(critical_time_step(100.0, 0.1), 0.02 * (std::sqrt(1.01) - 0.1), 1e-15);
  EXPECT_TRUE(std::isinf(critical_time_step(0.0, 0.0)));
}

// Two equal free masses on one spring: omega = sqrt(2 k / m) exactly, and the block Gershgorin
// bound is exact for it.
std::string dumbbell(double d) {
  std::ostringstream s;
  s << "gravity: [0, 0, 0]\nmax_time_step: 1.0\nbodies:\n  - name: d\n    type: custom\n"
    << "    nodes: [[0, 0, 0, 0.25], [1.01, 0, 0, 0.25]]\n"
    << "    springs: [[0, 1, 500, " << d << ", 1.0]]\n";
  return s.str();
}

TEST(CriticalStep, ExactForOneSpring) {
  // (Both bounds are exact here: one spring along x, two equal masses.)
  World w(model_from_yaml(dumbbell(0.0)));
  const double omega = std::sqrt(2.0 * 500.0 / 0.25);
  EXPECT_NEAR(w.stability().omega_max_rad_per_s, omega, 1e-9 * omega);
  EXPECT_NEAR(w.critical_time_step_s(), 2.0 / omega, 1e-12);
  EXPECT_NEAR(w.time_step_s(), 0.9 * 2.0 / omega, 1e-12);  // safety_factor 0.9
}

// Runs `steps` steps at dt = factor * dt_cr; true if no instability was detected.
bool stable_at(const std::string& yaml, double factor, int steps) {
  World w(model_from_yaml(yaml));
  const double dt_cr = w.critical_time_step_s();
  EXPECT_TRUE(w.set_time_step(factor * dt_cr));
  const bool ok = w.step_n(steps) == steps;
  EXPECT_TRUE(w.state().x.allFinite());
  if (ok) {
    EXPECT_LT(w.state().x.cwiseAbs().maxCoeff(), 10.0);
  }
  return ok;
}

TEST(CriticalStep, MeasuredLimitMatchesTheEstimate) {
  EXPECT_TRUE(stable_at(dumbbell(0.0), 0.99, 4000));
  EXPECT_FALSE(stable_at(dumbbell(0.0), 1.03, 4000));
}

TEST(CriticalStep, LaggedDampingLowersTheLimitAsPredicted) {
  // d = 2 N s/m: xi = (d / k) omega / 2 for this mode, dt_cr = (2/w)(sqrt(1 + xi^2) - xi).
  World w(model_from_yaml(dumbbell(2.0)));
  const double omega = std::sqrt(2.0 * 500.0 / 0.25);
  const double xi = 0.5 * omega * 2.0 / 500.0;
  EXPECT_NEAR(w.stability().damping_ratio, xi, 1e-12);
  EXPECT_NEAR(w.critical_time_step_s(), 2.0 / omega * (std::sqrt(1 + xi * xi) - xi), 1e-12);
  EXPECT_LT(w.critical_time_step_s(), 0.95 * 2.0 / omega);
  EXPECT_TRUE(stable_at(dumbbell(2.0), 0.99, 4000));
  EXPECT_FALSE(stable_at(dumbbell(2.0), 1.03, 4000));
}

TEST(CriticalStep, NeverOptimisticOnRandomSpringGraphs) {
  std::mt19937 rng(12345);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  int checked = 0;
  double worst_ratio = 0.0;  // dense / estimate, must stay <= 1
  for (int trial = 0; trial < 1200; ++trial) {
    const int n = 3 + trial % 7;
    Springs s;
    std::vector<double> mass(n);
    std::vector<std::uint8_t> fixed(n, 0);
    Matrix3Xd x(3, n);
    for (int i = 0; i < n; ++i) {
      mass[i] = std::pow(10.0, 2.0 * u01(rng) - 1.0);  // 0.1 .. 10 kg
      x.col(i) = Eigen::Vector3d(u01(rng), u01(rng), u01(rng));
      fixed[i] = u01(rng) < 0.15;
    }
    for (int a = 0; a < n; ++a) {
      for (int b = a + 1; b < n; ++b) {
        if (u01(rng) < 0.5) continue;
        const double l = (x.col(a) - x.col(b)).norm();
        // Rest lengths from 0.2 l (strong tension) to 1.8 l (compression).
        s.add(a, b, std::pow(10.0, 3.0 * u01(rng)), 0.0, l * (0.2 + 1.6 * u01(rng)),
              SpringFamily::kEdge);
      }
    }
    const StabilityEstimate est = estimate_critical_time_step(s, mass, fixed, x);
    const double dense = test::dense_omega_max(s, mass, fixed, x);
    if (dense == 0.0) continue;
    ++checked;
    worst_ratio = std::max(worst_ratio, dense / est.omega_max_rad_per_s);
    EXPECT_LE(dense, est.omega_max_rad_per_s * (1.0 + 1e-12)) << "trial " << trial;
    EXPECT_LE(est.critical_time_step_s, 2.0 / dense * (1.0 + 1e-12));
  }
  EXPECT_GE(checked, 1000);
  EXPECT_LE(worst_ratio, 1.0 + 1e-12);
}

TEST(CriticalStep, ShippedScenesAreWithinABoundOfTheTruth) {
  // On the shipped cloth and cube the bound is pessimistic by at most 1.5x (measured: 1.14x and
  // 1.36x; block Gershgorin alone gives 1.42x and 1.89x).
  for (const char* scene : {"config/cloth.yaml", "config/cube.yaml"}) {
    World w(build_model(load_scene_file(test::source_path(scene))));
    std::vector<std::uint8_t> fixed(w.state().pinned);
    const double dense =
        test::dense_omega_max(w.active_springs(), w.model().mass, fixed, w.state().x);
    const double ratio = w.stability().omega_max_rad_per_s / dense;
    EXPECT_GE(ratio, 1.0) << scene;
    EXPECT_LE(ratio, 1.5) << scene;
  }
}

TEST(CriticalStep, AFoldedClothOutgrowsTheFlatBoundButNotTheAnyConfigurationOne) {
  // An edge-only 8 x 8 cloth, flat at rest, then folded like an accordion onto one line: node
  // (r, c) at ((r + c) l0, 0, 0), every spring at its rest length and along x. Flat, a node's
  // springs pull in two directions (omega^2 near 4k/m); folded, all four pull along x (near
  // 8k/m): the flat, direction-aware bound is optimistic there, the direction-free one is not.
  const char* yaml = R"(
bodies: [{name: c, type: cloth, rows: 8, cols: 8, size: [0.7, 0.7], mass: 0.064,
          stiffness: 100}])";
  Model flat_model = model_from_yaml(yaml);
  const std::vector<std::uint8_t> fixed(64, 0);
  const Springs& s = flat_model.springs;
  const Matrix3Xd flat = flat_model.initial_positions;
  Matrix3Xd folded = Matrix3Xd::Zero(3, 64);
  for (int r = 0; r < 8; ++r)
    for (int c = 0; c < 8; ++c) folded(0, 8 * r + c) = 0.1 * (r + c);
  for (int k = 0; k < s.size(); ++k) {
    ASSERT_NEAR((folded.col(s.i[k]) - folded.col(s.j[k])).norm(), s.rest_length[k], 1e-12);
  }
  const double dense_flat = test::dense_omega_max(s, flat_model.mass, fixed, flat);
  const double dense_folded = test::dense_omega_max(s, flat_model.mass, fixed, folded);
  const StabilityEstimate current = estimate_critical_time_step(s, flat_model.mass, fixed, flat);
  const StabilityEstimate any = estimate_critical_time_step(
      s, flat_model.mass, fixed, flat, TimeStepBound::kAnyConfiguration);
  // k = 100 N/m, m = 1 g: flat omega_max < sqrt(4k/m) = 632.5 rad/s, folded near sqrt(8k/m).
  EXPECT_LT(dense_flat, std::sqrt(4.0 * 100 / 0.001));
  EXPECT_GT(dense_folded, 1.35 * dense_flat);
  EXPECT_LT(current.omega_max_rad_per_s, dense_folded);  // the flat bound fails when folded
  EXPECT_GE(any.omega_max_rad_per_s, dense_folded);      // the direction-free one holds
  EXPECT_LE(any.omega_max_rad_per_s, std::sqrt(8.0 * 100 / 0.001) * (1.0 + 1e-12));
}

TEST(CriticalStep, TimeStepBoundIsASceneKey) {
  const char* base = "bodies: [{name: c, type: cloth, rows: 8, cols: 8, size: [0.7, 0.7], "
                     "mass: 0.064, stiffness: 100}]\n";
  World current(model_from_yaml(base));
  World any(model_from_yaml(std::string("time_step_bound: any_configuration\n") + base));
  EXPECT_EQ(any.model().settings.time_step_bound, TimeStepBound::kAnyConfiguration);
  // Block Gershgorin against the refined bound: a smaller, safer critical step.
  EXPECT_GT(current.critical_time_step_s() / any.critical_time_step_s(), 1.1);
  EXPECT_NE(test::scene_error(std::string("time_step_bound: folded\n") + base)
                .find("time_step_bound: unknown bound 'folded' (expected one of: "
                      "current_configuration, any_configuration)"),
            std::string::npos);
}

}  // namespace
}  // namespace mass_spring_sim
