// Vertex block descent (src/core/integrators/vertex_block_descent.cpp) against an independent
// oracle, a backward-Euler step solved by Newton's method with a sparse direct solve
// (src/tools/backward_euler.h): converged, vbd is that step; each sweep gets closer; prescribed
// and cut nodes are honoured; bad input is refused.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <utility>

#include "alloc_counter.h"
#include "backward_euler.h"
#include "test_util.h"

namespace mass_spring_sim {
namespace {

using test::model_from_yaml;

// A damped cloth with spring damping on every spring, two pins and environmental damping:
// every term of the backward-Euler energy. Stiff enough (k = 5e4 N/m) that 100 critical steps
// (4 ms) are a step a user would take: the sweeps' convergence depends on the step against the
// cloth's slow modes, not only against the critical step.
// With bend springs (9 x 9) every block of eight nodes gathers its neighbours; without them, on
// 16 columns, the rows' blocks are strided (vertex_block_descent.cpp): both kernels are checked.
std::string cloth(int sweeps, bool bend = true) {
  const std::string size = bend ? "rows: 9, cols: 9" : "rows: 12, cols: 16";
  const std::string last = bend ? "8" : "15";
  return "environment_damping: 0.7\nvbd_iterations: " + std::to_string(sweeps) +
         "\nbodies:\n  - {name: c, type: cloth, " + size + ", mass: 0.2, stiffness: 5.0e4,"
         " damping: 0.5, shear: {stiffness: 2.0e4, damping: 0.2}" +
         (bend ? ", bend: {stiffness: 2000}" : "") + ", pinned: [0, " + last + "]}\n";
}

// The cloth after 0.2 s of central difference (it swings and folds), switched to vbd at
// `factor` times the central-difference critical step.
World swinging(int sweeps, double factor, bool bend = true) {
  World w(model_from_yaml(cloth(sweeps, bend)));
  const double dt_cr = w.critical_time_step_s();
  w.step_n(static_cast<int>(0.2 / w.time_step_s()));
  w.set_integrator(IntegratorType::kVertexBlockDescent);
  EXPECT_TRUE(w.set_time_step(factor * dt_cr));
  return w;
}

TEST(Vbd, ConvergedItIsTheBackwardEulerStepOfTheNewtonOracle) {
  // At 10 critical steps 1000 sweeps reach it to rounding; at 30 and more they do not (the
  // sweeps' convergence slows with the step: docs/trade_study.md).
  for (const auto& [factor, bend] : {std::pair{3.0, true}, std::pair{10.0, true},
                                     std::pair{10.0, false}}) {
    World w = swinging(1000, factor, bend);
    const tools::BackwardEulerStep oracle = tools::backward_euler_step(w, w.time_step_s());
    ASSERT_TRUE(oracle.converged) << factor;
    EXPECT_LT(oracle.residual_n, 1e-10);
    ASSERT_TRUE(w.step());
    // The step moved the cloth by far more than what is checked.
    EXPECT_GT((w.state().x - w.state().x_prev).colwise().norm().maxCoeff(), 1e-4) << factor;
    EXPECT_LT((w.state().x - oracle.x).colwise().norm().maxCoeff(), 1e-9) << factor;
    const Eigen::Matrix3Xd backward = (w.state().x - w.state().x_prev) / w.time_step_s();
    EXPECT_LT((w.state().v - backward).cwiseAbs().maxCoeff(), 1e-12);
  }
}

TEST(Vbd, MoreSweepsGetCloserToTheAnswer) {
  // Gauss-Seidel's distance to the answer need not fall at every sweep; over 16 times as many
  // it falls by far more than half.
  const double factor = 10.0;
  World start = swinging(1, factor);
  const tools::BackwardEulerStep oracle = tools::backward_euler_step(start, start.time_step_s());
  ASSERT_TRUE(oracle.converged);
  double last = INFINITY;
  for (int sweeps : {1, 16, 256}) {
    World w = swinging(sweeps, factor);
    ASSERT_TRUE(w.step());
    const double distance = (w.state().x - oracle.x).colwise().norm().maxCoeff();
    EXPECT_LT(distance, 0.5 * last) << sweeps << " sweeps";
    last = distance;
  }
  EXPECT_LT(last, 1e-6);
}

TEST(Vbd, PinsGrabsAndCutsAreHonoured) {
  World w(model_from_yaml(cloth(20)));
  w.set_integrator(IntegratorType::kVertexBlockDescent);
  ASSERT_TRUE(w.set_time_step(2e-3));
  const Eigen::Vector3d target(0.6, 0.5, 0.7);
  ASSERT_TRUE(w.grab("c", 80, target));
  ASSERT_TRUE(w.pin("c", {8}, true, {Eigen::Vector3d(1.1, 0.0, 0.05)}));
  ASSERT_TRUE(w.cut("c", {40}, nullptr));
  const Eigen::Vector3d cut_at = w.state().x.col(40);
  ASSERT_EQ(w.step_n(200), 200);
  EXPECT_EQ(Eigen::Vector3d(w.state().x.col(80)), target);
  EXPECT_EQ(Eigen::Vector3d(w.state().x.col(8)), Eigen::Vector3d(1.1, 0.0, 0.05));
  EXPECT_EQ(Eigen::Vector3d(w.state().x.col(40)), cut_at);
  EXPECT_EQ(w.instability_events(), 0);
}

TEST(Vbd, StepsAllocateNothing) {
  World w(model_from_yaml(cloth(10)));
  w.set_integrator(IntegratorType::kVertexBlockDescent);
  w.step_n(10);
  const std::size_t before = test::allocation_count();
  w.step_n(500);
  EXPECT_EQ(test::allocation_count() - before, 0u);
}

TEST(Vbd, SweepsOutOfRangeAreRefusedWithTheKey) {
  const std::string rope =
      "bodies: [{name: r, type: rope, nodes: 3, node_mass: 1, stiffness: 1}]\n";
  for (const char* bad : {"0", "1001", "-3"}) {
    EXPECT_EQ(test::scene_error(std::string("vbd_iterations: ") + bad + "\n" + rope),
              std::string("inline.yaml:1: vbd_iterations: must be in 1..1000, got ") + bad);
  }
  EXPECT_EQ(test::scene_error("vbd_iterations: 1000\n" + rope), "");
}

}  // namespace
}  // namespace mass_spring_sim
