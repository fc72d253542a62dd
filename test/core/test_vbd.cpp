// Vertex block descent (src/core/integrators/vertex_block_descent.cpp) against an independent
// oracle, a backward-Euler step solved by Newton's method with a sparse direct solve
// (src/tools/backward_euler.h): converged, vbd is that step; each sweep gets closer; prescribed
// and cut nodes are honoured; bad input is refused.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <tuple>
#include <utility>

#include "alloc_counter.h"
#include "backward_euler.h"
#include "integrators/multigrid.h"
#include "test_util.h"

namespace mass_spring_sim {
namespace {

using test::model_from_yaml;

// The benchmark's kind of cloth (bench/bench_scenes.h: 1 m, 0.2 kg, k = 500 N/m, d = 0.05 N s/m,
// two corners pinned), n x n nodes, hung for 0.05 s by central difference and switched to vbd
// at 100 critical steps, with or without the multigrid correction.
World soft_cloth(int n, int sweeps, bool multigrid, double factor = 100.0) {
  const std::string last = std::to_string(n - 1);
  World w(model_from_yaml(
      "vbd_iterations: " + std::to_string(sweeps) + "\nvbd_multigrid: " +
      (multigrid ? "true" : "false") + "\nbodies:\n  - {name: c, type: cloth, rows: " +
      std::to_string(n) + ", cols: " + std::to_string(n) + ", size: [1.0, 1.0], " +
      "mass: 0.2, stiffness: 500, damping: 0.05, shear: {stiffness: 500, damping: 0.05}, " +
      "pinned: [0, " + last + "]}\n"));
  const double dt_cr = w.critical_time_step_s();
  w.step_n(static_cast<int>(std::lround(0.05 / w.time_step_s())));
  w.set_integrator(IntegratorType::kVertexBlockDescent);
  EXPECT_TRUE(w.set_time_step(factor * dt_cr));
  return w;
}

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
    const Matrix3Xd backward = (w.state().x - w.state().x_prev) / w.time_step_s();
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

TEST(Vbd, ConvergedBdf2IsBackwardEulersStepFromItsOwnStart) {
  // BDF2's step of h is backward Euler's of 2h/3 from u^ = (4 u_t - u_{t-h}) / 3 with velocity
  // v^ = (4 v_t - v_{t-h}) / 3 (vertex_block_descent.cpp): the Newton oracle from (u^, v^)
  // gives it. On the swinging cloth after a first bdf2 step (so that the history is its own).
  World w = swinging(1000, 10.0);
  w.set_integrator(IntegratorType::kBdf2);
  const double h = w.time_step_s();
  ASSERT_TRUE(w.step());
  const Matrix3Xd u_prev = w.state().x_prev, v_prev = w.world_state().carried.at(0);
  // Where bdf2 starts from, as a world of its own.
  World start = swinging(1000, 10.0);
  WorldState st = w.world_state();
  st.state.x = (4.0 * w.state().x - u_prev) / 3.0;
  st.state.v = (4.0 * w.state().v - v_prev) / 3.0;
  ASSERT_TRUE(start.set_state(st));
  const tools::BackwardEulerStep oracle = tools::backward_euler_step(start, 2.0 * h / 3.0);
  ASSERT_TRUE(oracle.converged);
  ASSERT_TRUE(w.step());
  EXPECT_GT((w.state().x - w.state().x_prev).colwise().norm().maxCoeff(), 1e-4);
  // Free nodes only: the oracle holds the prescribed ones at u^, bdf2 at their targets.
  double distance = 0.0;
  for (int i = 0; i < w.state().x.cols(); ++i) {
    if (!w.state().pinned[i]) {
      distance = std::max(distance, (w.state().x.col(i) - oracle.x.col(i)).norm());
    }
  }
  EXPECT_LT(distance, 1e-9);
}

TEST(Vbd, TheMultigridReachesTheStepWhereSweepsAloneStall) {
  // At 30 and 100 critical steps the sweeps alone stall on the cloth's slow stretching modes (a
  // sweep moves them by about one node); with the coarse-grid correction before each sweep the
  // same 40 iterations get orders of magnitude closer to the oracle's step (measured on this
  // 64^2 cloth: 1.4e-5 m against 5.4e-9 m at 30x, 3.0e-4 m against 2.4e-6 m at 100x;
  // bench/vbd_convergence.cpp gives the 128^2 cloth's).
  const int n = 64;
  for (const auto& [factor, stalls_above, reaches_below] :
       {std::tuple{30.0, 2e-6, 5e-8}, std::tuple{100.0, 5e-5, 2e-5}}) {
    World start = soft_cloth(n, 1, false, factor);
    const tools::BackwardEulerStep oracle =
        tools::backward_euler_step(start, start.time_step_s());
    ASSERT_TRUE(oracle.converged) << factor;
    double distance[2];
    for (bool multigrid : {false, true}) {
      World w = soft_cloth(n, 40, multigrid, factor);
      ASSERT_TRUE(w.step());
      distance[multigrid] = (w.state().x - oracle.x).colwise().norm().maxCoeff();
    }
    EXPECT_GT(distance[0], stalls_above) << factor;
    EXPECT_LT(distance[1], reaches_below) << factor;
  }
}

TEST(Vbd, AFewIterationsAtALargeStepComeToRest) {
  // The cloth released flat with C = cM (c = 3/s) at 100 critical steps and 3 iterations comes
  // to rest. Started from u_t + h v_t, the iterations carried a ripple along the slack top edge
  // between the pins into every step (measured on the 128^2 cloth: 1.5 m/s after 10 s);
  // started from the velocity's smooth part they do not (1.4e-3 m/s; here 7.5e-4 m/s).
  World w = soft_cloth(64, 3, true);  // at 100 critical steps
  ASSERT_TRUE(w.set_environment_damping(3.0));
  const int steps = static_cast<int>(std::lround(10.0 / w.time_step_s()));
  ASSERT_EQ(w.step_n(steps), steps);
  EXPECT_LT(w.state().v.colwise().norm().maxCoeff(), 5e-3);
  EXPECT_EQ(w.instability_events(), 0);
}

TEST(Vbd, TheCoarseCorrectionTakesTheSmoothErrorAndLeavesTheRough) {
  // A = m/h^2 I + L on a 64 x 64 grid with edges and diagonals (k = 500 N/m, m/h^2 = 1 N/m, the
  // benchmark cloth's ratio at 100 critical steps), one corner eliminated. For a smooth error x
  // the correction of its residual A x is x to within a few per cent (measured: 1.6 %); of a
  // rough one (a checkerboard) it gives back a small part (7 %): the rest is the sweeps' work.
  const int n = 64, nodes = n * n - 1;  // node 0 eliminated
  std::vector<Eigen::Triplet<double>> t;
  auto index = [&](int r, int c) { return r * n + c - 1; };
  for (int q = 0; q < nodes; ++q) t.emplace_back(q, q, 1.0);
  for (int r = 0; r < n; ++r) {
    for (int c = 0; c < n; ++c) {
      for (const auto& [dr, dc] : {std::pair{0, 1}, std::pair{1, 0}, std::pair{1, 1},
                                   std::pair{1, -1}}) {
        const int r2 = r + dr, c2 = c + dc;
        if (r2 >= n || c2 < 0 || c2 >= n) continue;
        const int a = index(r, c), b = index(r2, c2);
        if (a >= 0) t.emplace_back(a, a, 500.0);
        if (b >= 0) t.emplace_back(b, b, 500.0);
        if (a >= 0 && b >= 0) {
          t.emplace_back(a, b, -500.0);
          t.emplace_back(b, a, -500.0);
        }
      }
    }
  }
  AggregationMultigrid::Sparse a(nodes, nodes);
  a.setFromTriplets(t.begin(), t.end());
  AggregationMultigrid mg;
  mg.build(a);
  ASSERT_GE(mg.levels(), 3);
  // Aggregates of about 3 x 3 nodes.
  EXPECT_GT(mg.size(1), nodes / 12);
  EXPECT_LT(mg.size(1), nodes / 6);
  EXPECT_LE(mg.size(mg.levels() - 1), 64);
  AggregationMultigrid::Rows3 smooth(nodes, 3), rough(nodes, 3), e(nodes, 3);
  for (int r = 0; r < n; ++r) {
    for (int c = 0; c < n; ++c) {
      const int q = index(r, c);
      if (q < 0) continue;
      const double x = r / (n - 1.0), y = c / (n - 1.0);
      smooth.row(q) << std::sin(M_PI * x / 2) * y, x * x, std::sin(M_PI * (x + y) / 4);
      rough.row(q).setConstant((r + c) % 2 == 0 ? 1.0 : -1.0);
    }
  }
  mg.coarse_correction(a * smooth, e);
  const double smooth_error = (e - smooth).norm() / smooth.norm();
  EXPECT_LT(smooth_error, 0.05);
  mg.coarse_correction(a * rough, e);
  EXPECT_LT(e.norm(), 0.15 * rough.norm());
  // A zero residual gives no correction, and a correction allocates nothing.
  mg.coarse_correction(AggregationMultigrid::Rows3::Zero(nodes, 3), e);
  EXPECT_EQ(e.cwiseAbs().maxCoeff(), 0.0);
  AggregationMultigrid::Rows3 r = a * smooth;
  const std::size_t at = test::allocation_count();
  mg.coarse_correction(r, e);
  EXPECT_EQ(test::allocation_count() - at, 0u);
}

TEST(Vbd, ALatticeCoarsensAsACloth) {
  // A node of a cube lattice has 26 springs: each is a small part of its diagonal, but all of
  // them are strong connections (strength is relative to the row's largest), so the aggregates
  // are 3 x 3 x 3 blocks. (Measured against sqrt(a_ii a_jj), none was strong: 729 nodes gave
  // 645 aggregates and a coarse level of 184 entries a row, 7x the cost of the sweeps.)
  const int n = 9, nodes = n * n * n;
  std::vector<Eigen::Triplet<double>> t;
  for (int q = 0; q < nodes; ++q) t.emplace_back(q, q, 1.0);
  for (int a = 0; a < nodes; ++a) {
    const int x = a % n, y = (a / n) % n, z = a / (n * n);
    for (int dz = -1; dz <= 1; ++dz) {
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
          const int x2 = x + dx, y2 = y + dy, z2 = z + dz;
          if (x2 < 0 || y2 < 0 || z2 < 0 || x2 >= n || y2 >= n || z2 >= n) continue;
          const int b = x2 + n * (y2 + n * z2);
          if (b <= a) continue;
          const double k = 100.0 / (dx * dx + dy * dy + dz * dz);  // weaker diagonals
          t.emplace_back(a, a, k);
          t.emplace_back(b, b, k);
          t.emplace_back(a, b, -k);
          t.emplace_back(b, a, -k);
        }
      }
    }
  }
  AggregationMultigrid::Sparse a(nodes, nodes);
  a.setFromTriplets(t.begin(), t.end());
  AggregationMultigrid mg;
  mg.build(a);
  ASSERT_GE(mg.levels(), 2);
  EXPECT_LE(mg.size(1), nodes / 15);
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
  EXPECT_EQ(test::scene_error("vbd_multigrid: 3\n" + rope),
            "inline.yaml:1: vbd_multigrid: expected true or false, got '3'");
  EXPECT_EQ(test::scene_error("vbd_multigrid: false\n" + rope), "");
}

}  // namespace
}  // namespace mass_spring_sim
