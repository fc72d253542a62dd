// The central-difference grid fast path (grid_kernel.h): when it is taken, that its float
// forces stay within stated tolerances of the double-precision general path over trajectories
// (positions and energy), that it follows pins, grabs and cuts as the general path does, that
// it conserves energy like the scheme should, that its results are bit-identical on any
// thread count and any row split, that the threads' row buffers share no cache line and their
// arenas no page, that the blow-up checks summed on the team have the bits of diagnostics()
// and roll back to the state of one thread, that steps allocate nothing, and that a system
// refusing its threads costs speed, not a crash.
#include <gtest/gtest.h>

#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

#include "alloc_counter.h"
#include "mass_spring_sim/core/forces.h"
#include "fast_path/grid_kernel.h"
#include "fast_path/thread_choice.h"
#include "test_util.h"

namespace mass_spring_sim {
namespace {

using test::model_from_yaml;

// A 32 x 32 cloth hanging from two corners, as the benchmark's (1 m, 0.2 kg, 500 N/m edges and
// shear, 0.05 N s/m), falling and swinging through large displacements.
const char* kHangingCloth = R"(
bodies:
  - {name: c, type: cloth, rows: 32, cols: 32, size: [1, 1], origin: [0, 0, 1], mass: 0.2,
     stiffness: 500, damping: 0.05, shear: {stiffness: 500, damping: 0.05}, pinned: [0, 31]})";

World world(const std::string& yaml, bool fast) {
  World w(model_from_yaml(yaml));
  w.set_fast_path(fast);
  EXPECT_EQ(w.fast_path_active(), fast);
  return w;
}

double max_displacement(const World& w) {
  return (w.state().x - w.model().initial_positions).colwise().norm().maxCoeff();
}

TEST(FastPath, TakenOnlyForEdgeAndShearCloths) {
  EXPECT_TRUE(World(model_from_yaml(kHangingCloth)).fast_path_active());
  const std::string cloth =
      "bodies: [{name: c, type: cloth, rows: 4, cols: 5, mass: 0.1, stiffness: 100";
  EXPECT_TRUE(World(model_from_yaml(cloth + "}]")).fast_path_active());  // edges only
  EXPECT_FALSE(World(model_from_yaml(cloth + ", bend: {stiffness: 10}}]")).fast_path_active());
  EXPECT_FALSE(World(model_from_yaml("fast_path: false\n" + cloth + "}]")).fast_path_active());
  EXPECT_FALSE(
      World(model_from_yaml(
                "bodies: [{name: r, type: rope, nodes: 5, node_mass: 0.1, stiffness: 10}]"))
          .fast_path_active());
  // A cube takes the lattice fast path (test_lattice_path.cpp).
  EXPECT_TRUE(World(model_from_yaml(
      "bodies: [{name: b, type: cube, cells: [2, 2, 2], size: [0.1, 0.1, 0.1], mass: 1,"
      " stiffness: 100}]")).fast_path_active());
  // A cloth beside a rope: the rope's nodes are not on a grid, so neither body takes it.
  EXPECT_FALSE(World(model_from_yaml(
      "bodies: [{name: c, type: cloth, rows: 4, cols: 5, mass: 0.1, stiffness: 100},"
      " {name: r, type: rope, nodes: 3, node_mass: 0.1, stiffness: 10, start: [0, 0, 2],"
      " end: [1, 0, 2]}]"))
                   .fast_path_active());
  World w(model_from_yaml(cloth + "}]"));
  int removed = 0;
  ASSERT_TRUE(w.cut("c", {7}, &removed));  // cut springs leave empty grid slots
  EXPECT_TRUE(w.fast_path_active());
  w.set_integrator(IntegratorType::kRk4);
  EXPECT_FALSE(w.fast_path_active());
  w.set_integrator(IntegratorType::kCentralDifference);
  EXPECT_TRUE(w.fast_path_active());
}

TEST(FastPath, FloatForcesStayCloseToTheDoublePathOverATrajectory) {
  // The cloth falls, swings by up to 1.5 m and its free corners whip: a chaotic motion, in which
  // any perturbation grows (measured on the double path alone: 1e-12 m on one node grows to
  // 1e-6 m in 1500 steps and to 2e-2 m in 3000). So the comparison is in two parts:
  // - the first 1000 steps (0.25 s, the fall), before chaos amplifies the rounding: positions
  //   within 1e-6 of the largest displacement and energy within 1e-5 of its range (1.1e-4 J;
  //   measured: 1.0e-6 of it with GCC and -march=native, 1.5e-6 with clang in the sanitizer
  //   build, whose float rounding differs);
  // - 4000 steps (1 s): the energy, which damping takes down, within 1 % of the double path's
  //   loss (the motions differ in detail, not in what they do).
  World d = world(kHangingCloth, false), f = world(kHangingCloth, true);
  ASSERT_EQ(d.time_step_s(), f.time_step_s());
  const double e0 = d.diagnostics().total_energy_j();
  double dx = 0.0, de = 0.0, e_range = 0.0, disp = 0.0;
  for (int n = 0; n < 4000; ++n) {
    ASSERT_TRUE(d.step());
    ASSERT_TRUE(f.step());
    if (n == 999) {
      disp = max_displacement(d);
      dx = (d.state().x - f.state().x).cwiseAbs().maxCoeff();
    }
    if (n < 1000 && n % 50 == 49) {
      const double ed = d.diagnostics().total_energy_j();
      de = std::max(de, std::abs(ed - f.diagnostics().total_energy_j()));
      e_range = std::max(e_range, std::abs(ed - e0));
    }
  }
  const double loss_d = e0 - d.diagnostics().total_energy_j();
  const double loss_f = e0 - f.diagnostics().total_energy_j();
  std::printf("  float vs double, 1000 steps: max |dx| %.3g m of max displacement %.3g m (%.2g), "
              "max |dE| %.3g J of energy range %.3g J (%.2g); 4000 steps: energy lost %.6g J "
              "(double) vs %.6g J (float)\n",
              dx, disp, dx / disp, de, e_range, de / e_range, loss_d, loss_f);
  EXPECT_GT(disp, 0.2);
  EXPECT_LT(dx, 1e-6 * disp);
  EXPECT_LT(de, 1e-5 * e_range);
  EXPECT_GT(loss_d, 0.0);
  EXPECT_NEAR(loss_f / loss_d, 1.0, 0.01);
}

TEST(FastPath, MaterialClothLumpedByAreaAsTheDoublePath) {
  // A material cloth given a density has its mass lumped by area (builders.cpp, material_cloth):
  // a corner a quarter of an inner node, a border node half. The grid path then reads each
  // node's 1/m; it must follow the double path as on the builder's even masses. 300 steps (0.3
  // s), before the motion's chaos amplifies the float rounding (measured, on the double path
  // alone: 1e-12 m on one node grows to 1e-8 m in 1000 steps, with even masses as with these).
  const char* scene = R"(
environment_damping: 0.5
bodies:
  - {name: c, type: cloth, rows: 16, cols: 16, size: [0.3, 0.3], origin: [0, 0, 1],
     youngs_modulus: 5.0e4, thickness: 0.002, density: 1000, damping: 0.001, pinned: [0, 15]})";
  World d = world(scene, false), f = world(scene, true);
  const double inner = 1000 * 0.002 * 0.02 * 0.02;  // rho t A_cell, cells of 0.02 m
  ASSERT_DOUBLE_EQ(f.model().mass[0], inner / 4);
  ASSERT_DOUBLE_EQ(f.model().mass[1], inner / 2);
  ASSERT_DOUBLE_EQ(f.model().mass[17], inner);
  ASSERT_EQ(d.time_step_s(), f.time_step_s());
  // The same cloth with its mass spread evenly, on the fast path.
  Model even = f.model();
  for (int n = 0; n < even.node_count(); ++n) {
    even.mass[n] = 1000 * 0.002 * 0.3 * 0.3 / even.node_count();
    even.inv_mass[n] = 1.0 / even.mass[n];
  }
  World evenly(even);
  ASSERT_TRUE(evenly.fast_path_active());
  for (World* w : {&d, &f, &evenly}) ASSERT_EQ(w->step_n(300), 300);
  const double disp = max_displacement(d);
  const double dx = (d.state().x - f.state().x).cwiseAbs().maxCoeff();
  const double apart = (evenly.state().x - f.state().x).cwiseAbs().maxCoeff();
  std::printf("  material cloth lumped by area, 300 steps: fast path %.3g m from the double path, "
              "of moves up to %.3g m; %.3g m from the cloth lumped evenly\n", dx, disp, apart);
  EXPECT_GT(disp, 0.05);
  EXPECT_LT(dx, 1e-7);
  EXPECT_GT(apart, 1e-3 * disp);
}

TEST(FastPath, PinsGrabsAndCutsAsTheDoublePath) {
  const char* scene = R"(
environment_damping: 0.5
bodies:
  - {name: c, type: cloth, rows: 12, cols: 10, mass: 0.1, stiffness: 300, damping: 0.02,
     shear: {stiffness: 100}, pinned: [0, 9]})";
  World d = world(scene, false), f = world(scene, true);
  const Eigen::Vector3d grab_target = d.state().x.col(115) + Eigen::Vector3d(0.0, 0.05, 0.02);
  const Eigen::Vector3d pin_target = d.state().x.col(0) + Eigen::Vector3d(-0.02, 0.0, 0.01);
  for (World* w : {&d, &f}) {
    int removed = 0;
    ASSERT_TRUE(w->cut("c", {44, 45}, &removed));
    ASSERT_TRUE(w->grab("c", 115, grab_target));
    ASSERT_TRUE(w->pin("c", {0}, true, {pin_target}));
    ASSERT_TRUE(w->fast_path_active() == (w == &f));
    ASSERT_EQ(w->step_n(300), 300);
  }
  EXPECT_EQ(f.state().x.col(115), grab_target);
  EXPECT_EQ(f.state().x.col(0), pin_target);
  EXPECT_EQ(f.state().x.col(44), d.state().x.col(44));  // cut nodes stay where they were
  // The moved pin and the grab jerk the cloth, which amplifies rounding; measured after 300
  // steps: 1.9e-7 m and 1.9e-5 m/s apart (of moves of centimetres at up to 1 m/s).
  EXPECT_LT((d.state().x - f.state().x).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_LT((d.state().v - f.state().v).cwiseAbs().maxCoeff(), 1e-4);
}

// A 12 x 10 cloth with damped edge and shear springs, pinned at two corners, for the tests of
// springs and nodes of their own (the builder's scene, then changed in the model).
const char* kOwnCloth = R"(
environment_damping: 0.5
bodies:
  - {name: c, type: cloth, rows: 12, cols: 10, mass: 0.1, stiffness: 300, damping: 0.02,
     shear: {stiffness: 100, damping: 0.01}, pinned: [0, 9]})";

// A model of kOwnCloth with springs or nodes changed, 300 steps on the double path and on the
// fast path, and the builder's kOwnCloth on the fast path at the same step: how far (max |dx|,
// m) the fast path is from the double path, and from the builder's cloth.
std::pair<double, double> own_against_double_path(const Model& m) {
  World d(m), f(m), builder(model_from_yaml(kOwnCloth));
  d.set_fast_path(false);
  EXPECT_TRUE(f.fast_path_active());
  EXPECT_TRUE(builder.fast_path_active());
  EXPECT_TRUE(d.set_time_step(f.time_step_s()));
  EXPECT_TRUE(builder.set_time_step(f.time_step_s()));
  for (World* w : {&d, &f, &builder}) EXPECT_EQ(w->step_n(300), 300);
  return {(d.state().x - f.state().x).cwiseAbs().maxCoeff(),
          (builder.state().x - f.state().x).cwiseAbs().maxCoeff()};
}

TEST(FastPath, SpringsOfTheirOwnStiffnessAndDampingAsTheDoublePath) {
  // The builder's cloths give every spring of a family one stiffness and one damping, and the
  // fast path then keeps just those two values per family (grid_kernel.h); a family whose
  // springs differ keeps an array of each. Here every 7th spring is stiffer and every 5th more
  // damped: the fast path must follow the double path as closely as on a uniform cloth (were
  // the differing springs given the family's first values, the paths would part by far more).
  Model m = model_from_yaml(kOwnCloth);
  for (int s = 0; s < m.springs.size(); s += 7) m.springs.stiffness[s] *= 2.5;
  for (int s = 0; s < m.springs.size(); s += 5) m.springs.damping[s] *= 4.0;
  const auto [paths, springs] = own_against_double_path(m);
  // Measured: the paths 9.4e-10 m apart, the uniform cloth 7.3e-3 m away from the fast path.
  std::printf("  springs of their own k and d, 300 steps: fast path %.3g m from the double path, "
              "%.3g m from the uniform cloth\n", paths, springs);
  EXPECT_LT(paths, 1e-7);
  EXPECT_GT(springs, 1e-3);
}

TEST(FastPath, RestLengthsAndMassesOfTheirOwnAsTheDoublePath) {
  // The builder's rest lengths differ within a family by a few units in the last place, and the
  // fast path keeps them as one double plus a float offset per spring, the same doubles in half
  // the bytes; given `mass`, its node masses are all equal, and it keeps one 1/m (grid_kernel.h,
  // and MaterialClothLumpedByAreaAsTheDoublePath for a cloth lumped by area). Here every
  // 3rd spring is 0.1 % longer at rest (offsets no float holds: every family keeps doubles) and
  // every 4th node twice as heavy: the fast path must follow the double path as closely as on
  // the builder's cloth, and be far from that cloth.
  const Model builder = model_from_yaml(kOwnCloth);
  Model m = builder;
  for (int s = 0; s < m.springs.size(); s += 3) m.springs.rest_length[s] *= 1.001;
  for (int n = 0; n < m.node_count(); n += 4) {
    m.mass[n] *= 2.0;
    m.inv_mass[n] = 1.0 / m.mass[n];
  }
  const auto [paths, own] = own_against_double_path(m);
  // Measured: the paths 2.1e-9 m apart, the builder's cloth 6.9e-3 m away from the fast path.
  std::printf("  rest lengths and masses of their own, 300 steps: fast path %.3g m from the double "
              "path, %.3g m from the builder's cloth\n", paths, own);
  EXPECT_LT(paths, 1e-7);
  EXPECT_GT(own, 1e-3);
  // Where the offsets hold every rest length, each family keeps 4 bytes a slot instead of 8:
  // 4 families x (rows x cols + 16 slots of padding) x 4 bytes fewer than with doubles.
  GridKernel offsets, doubles;
  ASSERT_TRUE(offsets.build(builder, builder.springs));
  ASSERT_TRUE(doubles.build(m, m.springs));
  EXPECT_EQ(doubles.bytes() - offsets.bytes(), 4u * (12 * 10 + 16) * 4);
}

TEST(FastPath, SpringFamiliesASceneDoesNotDeclareCostNothing) {
  // A cloth of edge springs only: the diagonal families have no spring, and the fast path
  // stores and reads nothing for them (grid_kernel.h, Params::none), yet follows the double
  // path as closely as with them.
  const char* edges = R"(
environment_damping: 0.5
bodies:
  - {name: c, type: cloth, rows: 12, cols: 10, mass: 0.1, stiffness: 300, damping: 0.02,
     pinned: [0, 9]})";
  World d = world(edges, false), f = world(edges, true);
  for (World* w : {&d, &f}) ASSERT_EQ(w->step_n(300), 300);
  const double paths = (d.state().x - f.state().x).cwiseAbs().maxCoeff();
  // Measured: 1.6e-9 m apart, of moves up to 0.46 m.
  std::printf("  edges only, 300 steps: fast path %.3g m from the double path, moved %.3g m\n",
              paths, max_displacement(f));
  EXPECT_LT(paths, 1e-7);
  EXPECT_GT(max_displacement(f), 1e-2);
  // Edges and shear: four families of rows x cols + 16 offsets (4 bytes each); edges: two.
  const Model shear_cloth = model_from_yaml(kOwnCloth), edge_cloth = model_from_yaml(edges);
  GridKernel both, edge_only;
  ASSERT_TRUE(both.build(shear_cloth, shear_cloth.springs));
  ASSERT_TRUE(edge_only.build(edge_cloth, edge_cloth.springs));
  EXPECT_EQ(both.bytes(), 4u * (12 * 10 + 16) * 4);
  EXPECT_EQ(edge_only.bytes(), 2u * (12 * 10 + 16) * 4);
}

TEST(FastPath, EnergyBoundedWithoutDamping) {
  // Energy.BoundedWithoutDamping (test_physics.cpp) on the fast path: the same free cloth
  // stretched 10 %, undamped, at 0.3 of the critical step for 120 000 steps. The float
  // rounding takes the chaotic trajectory elsewhere, but the energy stays on the double path's
  // plateau: no drift, and the same mean. (Measured: window maxima up to 1.108 E0 against
  // 1.087 for the double path, plateau means 1.056-1.058 for both.)
  double mean[2] = {0.0, 0.0};
  for (int fast = 0; fast < 2; ++fast) {
    Model model = model_from_yaml(
        "gravity: [0, 0, 0]\nbodies:\n  - {name: c, type: cloth, rows: 8, cols: 8, mass: 0.1,"
        " stiffness: 300, shear: {stiffness: 100}, damping: 0}\n");
    model.initial_positions *= 1.1;
    World w(std::move(model));
    w.set_fast_path(fast == 1);
    ASSERT_TRUE(w.set_time_step(0.3 * w.critical_time_step_s()));
    const double e0 = w.diagnostics().total_energy_j();
    double early = 0.0, late = 0.0, hi = 0.0;
    for (int k = 0; k < 12; ++k) {
      double m = 0.0;
      for (int n = 0; n < 10000; ++n) {
        ASSERT_TRUE(w.step());
        const double e = w.diagnostics().total_energy_j() / e0;
        hi = std::max(hi, e);
        m += e / 10000;
      }
      (k < 6 ? early : late) = std::max(k < 6 ? early : late, m);
      if (k >= 6) mean[fast] += m / 6;
    }
    EXPECT_LT(hi, 1.12) << fast;
    EXPECT_LT(late / early, 1.01) << fast;
  }
  EXPECT_NEAR(mean[1] / mean[0], 1.0, 0.005);
}

// 23 rows: blocks of uneven size on any thread count from 2 on (the tests of bits below).
const char* kBlockCloth = R"(
environment_damping: 0.1
bodies:
  - {name: c, type: cloth, rows: 23, cols: 17, mass: 0.1, stiffness: 300, damping: 0.02,
     shear: {stiffness: 100}, pinned: [0, 16]})";

TEST(FastPath, BitIdenticalOnAnyThreadCount) {
  // Rows split in 1, 2, 3 and 5 blocks: every spring force is computed by the same code from the
  // same inputs, every node sums in the same order.
  // 1200 steps: past the first trial of ThreadChoice (steps 1025-1088 run the other way), so the
  // steps mix the team and the calling thread alone.
  const int steps = ThreadChoice::kMinWindow + ThreadChoice::kTrialSteps + 112;
  World one(model_from_yaml(kBlockCloth));
  ASSERT_TRUE(one.fast_path_active());
  ASSERT_EQ(one.step_n(steps), steps);
  for (int threads : {2, 3, 5}) {
    World w(model_from_yaml(kBlockCloth));
    ASSERT_TRUE(w.set_threads(threads));
    ASSERT_EQ(w.step_n(steps), steps);
    EXPECT_EQ(w.state().x, one.state().x) << threads;
    EXPECT_EQ(w.state().v, one.state().v) << threads;
    EXPECT_EQ(w.state_hash(), one.state_hash()) << threads;
  }
  EXPECT_EQ(one.threads_in_use(), 1);
}

TEST(FastPath, BitIdenticalOnAnyRowSplit) {
  // RowBalance moves the block boundaries between steps (thread_choice.h): a lopsided split, a
  // move in the middle of the run and the moves the team's timings make give the same bits as
  // one block on the calling thread.
  World w(model_from_yaml(kBlockCloth));
  ASSERT_TRUE(w.fast_path_active());
  StepParams params;
  params.dt_s = w.time_step_s();
  params.environment_damping_per_s = 0.1;
  params.spring_damping = true;
  Matrix3Xd x1 = w.state().x, p1 = w.state().x_prev, v1 = w.state().v;
  Matrix3Xd x3 = x1, p3 = p1, v3 = v1;
  GridKernel one, three;
  ASSERT_TRUE(one.build(w.model(), w.active_springs()));
  ASSERT_TRUE(three.build(w.model(), w.active_springs()));
  one.make_blocks(1);
  three.make_blocks(3);
  const double lopsided[3] = {0.1, 0.6, 0.3}, other[3] = {0.45, 0.1, 0.45},
               thin[3] = {0.48, 0.001, 0.519};
  three.set_row_shares(lopsided);
  // 23 rows: round(2.3) = 2 and round(16.1) = 16.
  EXPECT_EQ(three.block_rows(0), std::make_pair(0, 2));
  EXPECT_EQ(three.block_rows(1), std::make_pair(2, 16));
  EXPECT_EQ(three.block_rows(2), std::make_pair(16, 23));
  params.threads = 1;
  StepParams params3 = params;
  params3.threads = 3;
  // The team's own measurements move the boundaries too, every RowBalance::kWindow steps.
  for (int i = 0; i < 400; ++i) {
    if (i == 200) {
      three.set_row_shares(other);
      EXPECT_EQ(three.block_rows(1), std::make_pair(10, 13));  // round(10.35), round(12.65)
    }
    if (i == 300) {
      // A thread measured very slow keeps one row: its block waits for both neighbours'
      // flags before it writes that row (grid_kernel.cpp, step).
      three.set_row_shares(thin);
      EXPECT_EQ(three.block_rows(1), std::make_pair(11, 12));  // round(11.04), then one row
    }
    ASSERT_TRUE(one.step(w.model(), params, x1, p1, v1));
    ASSERT_TRUE(three.step(w.model(), params3, x3, p3, v3));
  }
  EXPECT_GT((x1 - w.state().x).cwiseAbs().maxCoeff(), 1e-4);  // it moved
  EXPECT_EQ(x3, x1);
  EXPECT_EQ(p3, p1);
  EXPECT_EQ(v3, v1);
}

// The world of BatchesAreTheBitsOfSingleSteps after its scripted run: a cut, a grab of a node
// in the last rows, a pin moved, the grab moved; stepped one step() at a time or in step_n.
// kHangingCloth at 300 x 300 nodes: a body whose batches on one thread sweep several steps
// together (GridKernel::run_waves, from kWaveNodes nodes).
const char* kWaveCloth = R"(
bodies:
  - {name: c, type: cloth, rows: 300, cols: 300, size: [1, 1], origin: [0, 0, 1], mass: 0.2,
     stiffness: 500, damping: 0.05, shear: {stiffness: 500, damping: 0.05}, pinned: [0, 299]})";

World scripted_run(const char* scene, int threads, bool batches) {
  const test::Script script{"c", {500, 501}, 1000, 0, Eigen::Vector3d(0.0, 0.05, 0.02),
                            Eigen::Vector3d(-0.02, 0.0, 0.01), Eigen::Vector3d(0.03, 0.0, 0.0)};
  return test::scripted_run(scene, script, threads, batches);
}

TEST(FastPath, BatchesAreTheBitsOfSingleSteps) {
  // World::step_n runs the steps up to each blow-up check as one phase of the team
  // (GridKernel::step_n): the threads wait for their neighbours' rows only, and each puts the
  // prescribed nodes of its rows at their targets after each step; on one thread, a body of
  // 300^2 nodes sweeps several steps together (run_waves). The same bits as one step() at a
  // time on one thread, on 1, 2 and 3 threads (on 1 and 2 for the large cloth, whose waves run
  // on one thread), with pins, grabs and cuts.
  for (const char* scene : {kHangingCloth, kWaveCloth}) {
    const World reference = scripted_run(scene, 1, false);
    EXPECT_GT(max_displacement(reference), 0.01);  // it moved
    for (int threads : {1, 2, 3}) {
      if (scene == kWaveCloth && threads == 3) continue;
      for (bool batches : {false, true}) {
        const World w = scripted_run(scene, threads, batches);
        EXPECT_EQ(w.state().step, 300) << threads << batches;
        EXPECT_EQ(w.state().time_s, reference.state().time_s) << threads << batches;
        EXPECT_EQ(w.state().x, reference.state().x) << threads << batches;
        EXPECT_EQ(w.state().x_prev, reference.state().x_prev) << threads << batches;
        EXPECT_EQ(w.state().v, reference.state().v) << threads << batches;
        EXPECT_EQ(w.state_hash(), reference.state_hash()) << threads << batches;
        EXPECT_EQ(w.instability_events(), 0);
      }
    }
  }
}

// Pins for GridKernel::step_n: puts `nodes` at `at` after each step (a Prescribe).
struct TestPins {
  double* x = nullptr;
  std::vector<int> nodes;
  std::vector<Eigen::Vector3d> at;
  GridKernel::Prescribe prescribe() {
    GridKernel::Prescribe p;
    p.context = this;
    p.fn = [](void* c, int begin, int end) {
      TestPins& pins = *static_cast<TestPins*>(c);
      for (std::size_t i = 0; i < pins.nodes.size(); ++i) {
        const int n = pins.nodes[i];
        if (n < begin || n >= end) continue;
        for (int d = 0; d < 3; ++d) pins.x[3 * n + d] = pins.at[i][d];
      }
    };
    return p;
  }
};

TEST(FastPath, WavesOfStepsAreTheBitsOfSingleSteps) {
  // A batch on one thread sweeps several steps of a large body together, in one pass over its
  // rows (GridKernel::run_waves). On a small cloth with waves forced, 2 to 8 steps a wave, in
  // batches of 37 steps (not a multiple of any): the same bits as single steps, with pins put
  // at their targets after each step (one moved off its place) and springs cut out.
  World w(model_from_yaml(kBlockCloth));
  int removed = 0;
  ASSERT_TRUE(w.cut("c", {200}, &removed));
  ASSERT_TRUE(w.fast_path_active());
  StepParams params;
  params.dt_s = w.time_step_s();
  params.environment_damping_per_s = 0.1;
  params.spring_damping = true;
  params.threads = 1;
  const auto run = [&](int levels, int batch, Matrix3Xd& x, Matrix3Xd& p,
                       Matrix3Xd& v) {
    x = w.state().x;
    p = w.state().x_prev;
    v = w.state().v;
    TestPins pins;
    pins.x = x.data();
    pins.nodes = {0, 16};
    pins.at = {x.col(0) + Eigen::Vector3d(0.01, 0.0, 0.02), x.col(16)};
    GridKernel kernel;
    EXPECT_TRUE(kernel.build(w.model(), w.active_springs()));
    kernel.make_blocks(1);
    EXPECT_EQ(kernel.wave_levels(0), 1);  // 23 x 17 nodes: below the size of its own choice
    kernel.set_wave_levels(levels);
    EXPECT_EQ(kernel.wave_levels(0), levels);
    for (int done = 0; done < 148; done += batch) {
      EXPECT_EQ(kernel.step_n(w.model(), params, x, p, v, batch, pins.prescribe()), batch);
    }
  };
  Matrix3Xd x1, p1, v1;
  run(1, 1, x1, p1, v1);
  EXPECT_GT((x1 - w.state().x).cwiseAbs().maxCoeff(), 1e-3);  // it moved
  for (int levels : {2, 3, 4, 8}) {
    Matrix3Xd x, p, v;
    run(levels, 37, x, p, v);
    EXPECT_EQ(x, x1) << levels;
    EXPECT_EQ(p, p1) << levels;
    EXPECT_EQ(v, v1) << levels;
  }
  // The first non-finite step of a batch in waves, as single steps find it: a step a million
  // times the critical one overflows within a few steps.
  params.dt_s = 1e6 * w.critical_time_step_s();
  const auto first_bad = [&](int levels, bool batch) {
    Matrix3Xd x = w.state().x, p = w.state().x_prev, v = w.state().v;
    GridKernel kernel;
    EXPECT_TRUE(kernel.build(w.model(), w.active_springs()));
    kernel.make_blocks(1);
    kernel.set_wave_levels(levels);
    if (batch) return kernel.step_n(w.model(), params, x, p, v, 64, GridKernel::Prescribe());
    int good = 0;
    while (good < 64 && kernel.step(w.model(), params, x, p, v)) ++good;
    return good;
  };
  const int good = first_bad(1, false);
  ASSERT_GT(good, 1);
  ASSERT_LT(good, 64);
  for (int levels : {3, 4}) EXPECT_EQ(first_bad(levels, true), good) << levels;
  // The size rule: a 300^2 cloth sweeps 4 steps together, the 23 x 17 one 1 (above).
  const Model big = model_from_yaml(kWaveCloth);
  GridKernel kernel;
  ASSERT_TRUE(kernel.build(big, big.springs));
  kernel.make_blocks(1);
  EXPECT_EQ(kernel.wave_levels(0), 4);
}

TEST(FastPath, ABatchReportsItsFirstNonFiniteStepAsSingleStepsDo) {
  // A time step a million times the critical one: the positions overflow to infinity within
  // a batch, before any energy check can see the growth. The team runs on to the end of the
  // batch; the world must report the step and time of the first non-finite step, as step()
  // does, and roll back to the same state.
  const auto blow_up = [](int threads, bool batches) {
    World w(model_from_yaml(kHangingCloth));
    EXPECT_TRUE(w.set_threads(threads));
    EXPECT_EQ(w.step_n(40), 40);
    EXPECT_TRUE(w.set_time_step(1e6 * w.critical_time_step_s()));
    int good = 0;
    if (batches) {
      good = w.step_n(1000);
    } else {
      while (good < 1000 && w.step()) ++good;
    }
    return std::make_pair(good, std::move(w));
  };
  const auto [good, reference] = blow_up(1, false);
  ASSERT_LT(good, 1000);
  ASSERT_EQ(reference.instability_events(), 1);
  // Not at a check (a multiple of 32 steps): the first non-finite position stopped it.
  const std::int64_t failed_at = reference.instability().step;
  EXPECT_EQ(failed_at, 40 + good + 1);
  EXPECT_NE(failed_at % 32, 0) << failed_at;
  EXPECT_EQ(reference.instability().reason.rfind("non-finite position at step " +
                                                     std::to_string(failed_at),
                                                 0),
            0u)
      << reference.instability().reason;
  for (int threads : {1, 2}) {
    const auto [g, w] = blow_up(threads, true);
    EXPECT_EQ(g, good) << threads;
    EXPECT_EQ(w.instability_events(), 1) << threads;
    EXPECT_EQ(w.instability().step, failed_at) << threads;
    EXPECT_EQ(w.instability().time_s, reference.instability().time_s) << threads;
    EXPECT_EQ(w.instability().reason, reference.instability().reason) << threads;
    EXPECT_EQ(w.state_hash(), reference.state_hash()) << threads;  // the same roll-back
    EXPECT_TRUE(w.state().x.allFinite());
  }
}

TEST(FastPath, ReportsTheThreadsItsLastStepRanOn) {
  World w(model_from_yaml(kHangingCloth));
  ASSERT_TRUE(w.set_threads(2));
  ASSERT_TRUE(w.fast_path_active());
  w.step_n(10);  // the first window of ThreadChoice runs the team
  EXPECT_EQ(w.threads_in_use(), 2);
  // The general path does not choose: it reports the count it was given.
  w.set_fast_path(false);
  w.step_n(10);
  EXPECT_EQ(w.threads_in_use(), 2);
  // The other integrators run on the calling thread, whatever the count.
  w.set_integrator(IntegratorType::kRk4);
  w.step_n(10);
  EXPECT_EQ(w.threads_in_use(), 1);
  w.set_integrator(IntegratorType::kCentralDifference);
  ASSERT_TRUE(w.set_threads(1));
  w.step_n(10);
  EXPECT_EQ(w.threads_in_use(), 1);
}

// Buffers of `Vector` (floats) of sizes 1, 33 and 145 and more in turn: whether each starts on a
// `unit` boundary and no two share a unit (the next allocation starts past its last one).
template <typename Vector>
void expect_whole_units(std::size_t unit, int count) {
  std::vector<Vector> buffers;
  for (int i = 0; i < count; ++i) buffers.emplace_back(i % 3 == 0 ? 1 : i % 3 == 1 ? 33 : 145 + i);
  std::vector<std::pair<std::uintptr_t, std::uintptr_t>> units;  // [first unit, last unit]
  for (const Vector& b : buffers) {
    const auto begin = reinterpret_cast<std::uintptr_t>(b.data());
    const auto last = begin + b.size() * sizeof(float) - 1;
    EXPECT_EQ(begin % unit, 0u);
    units.emplace_back(begin / unit, last / unit);
  }
  for (std::size_t i = 0; i < units.size(); ++i) {
    for (std::size_t j = i + 1; j < units.size(); ++j) {
      const bool overlap = units[i].first <= units[j].second && units[j].first <= units[i].second;
      EXPECT_FALSE(overlap) << "buffers " << i << " and " << j << " share a unit of " << unit;
    }
  }
}

TEST(FastPath, RowBuffersOwnWholeLinePairsAndPages) {
  // Buffers that different threads write must never share a cache line: a LineVector starts on
  // a kLinePair boundary and owns whole pairs; the row buffers' arenas (PageVector) own whole
  // pages, so that no thread's prefetcher runs into another's. Sizes that are not multiples of
  // a pair (1, 33 and 145 floats and up: 4, 132 and 580 bytes and up).
  expect_whole_units<LineVector<float>>(kLinePair, 30);
  expect_whole_units<PageVector<float>>(kPage, 12);
}

// 70 x 70 nodes: 3 node chunks and 10 spring chunks of the energy sums (forces.h, kEnergyChunk),
// the last of each partial.
const char* kChunkedCloth = R"(
bodies:
  - {name: c, type: cloth, rows: 70, cols: 70, size: [1, 1], origin: [0, 0, 1], mass: 0.2,
     stiffness: 500, damping: 0.05, shear: {stiffness: 500, damping: 0.05}, pinned: [0, 69]})";

TEST(FastPath, TeamCheckSumsAreDiagnosticsBitForBit) {
  // The blow-up check sums its energies on the team (World::check_energy_sums): the same bits
  // as diagnostics() on one thread, whichever thread summed which chunk.
  World w(model_from_yaml(kChunkedCloth));
  ASSERT_TRUE(w.set_threads(2));
  ASSERT_TRUE(w.fast_path_active());
  ASSERT_EQ(energy_chunks(w.model().node_count()), 3);
  ASSERT_EQ(energy_chunks(w.active_springs().size()), 10);
  ASSERT_EQ(w.step_n(300), 300);
  ASSERT_EQ(w.threads_in_use(), 2);  // the first window of ThreadChoice runs the team
  const Diagnostics d = w.diagnostics();
  ASSERT_GT(d.kinetic_energy_j, 1e-3);  // falling and swinging: every sum is far from zero
  const World::EnergySums all = w.check_energy_sums(true);
  EXPECT_EQ(all.kinetic_j, d.kinetic_energy_j);
  EXPECT_EQ(all.elastic_j, d.elastic_energy_j);
  EXPECT_EQ(all.gravitational_j, d.gravitational_energy_j);
  EXPECT_EQ(all.kinetic_j + (all.elastic_j + all.gravitational_j), d.total_energy_j());
  const World::EnergySums kinetic = w.check_energy_sums(false);
  EXPECT_EQ(kinetic.kinetic_j, d.kinetic_energy_j);
  EXPECT_EQ(kinetic.gravitational_j, d.gravitational_energy_j);
  EXPECT_EQ(kinetic.elastic_j, 0.0);
}

TEST(FastPath, TeamSnapshotRollsBackToTheStateOfOneThread) {
  // The snapshot of a checked state is copied by chunks on the team (World::take_snapshot):
  // after a blow-up the state rolled back to must be, in every field, the state a one-thread
  // world has at that step.
  World team(model_from_yaml(kChunkedCloth));
  ASSERT_TRUE(team.set_threads(2));
  ASSERT_EQ(team.step_n(256), 256);
  ASSERT_EQ(team.threads_in_use(), 2);
  ASSERT_TRUE(team.set_time_step(3.0 * team.critical_time_step_s()));
  const int good = team.step_n(100000);
  ASSERT_LT(good, 2000);
  ASSERT_EQ(team.instability_events(), 1);
  const std::int64_t back_to = team.state().step;
  ASSERT_GE(back_to, 256);  // the snapshot of set_time_step or of a later check, on the team
  EXPECT_NE(team.instability().reason.find("rolled back to step " + std::to_string(back_to)),
            std::string::npos)
      << team.instability().reason;
  World one(model_from_yaml(kChunkedCloth));
  ASSERT_EQ(one.step_n(256), 256);
  ASSERT_TRUE(one.set_time_step(3.0 * one.critical_time_step_s()));
  ASSERT_EQ(one.step_n(static_cast<int>(back_to - 256)), back_to - 256);
  EXPECT_EQ(team.state().x, one.state().x);
  EXPECT_EQ(team.state().x_prev, one.state().x_prev);
  EXPECT_EQ(team.state().v, one.state().v);
  EXPECT_EQ(team.state().target, one.state().target);
  EXPECT_EQ(team.state().time_s, one.state().time_s);
  EXPECT_EQ(team.state_hash(), one.state_hash());
}

TEST(FastPath, StepsAllocateNothing) {
  // The counter counts: building a world allocates (a counter stuck at zero fails here).
  const std::size_t at_start = test::allocation_count();
  World w(model_from_yaml(kHangingCloth));
  ASSERT_GT(test::allocation_count(), at_start + 10);
  ASSERT_TRUE(w.set_threads(2));
  ASSERT_TRUE(w.fast_path_active());
  w.step_n(10);
  const std::size_t before = test::allocation_count();
  w.step_n(1000);  // includes the periodic blow-up checks and snapshots
  EXPECT_EQ(test::allocation_count() - before, 0u);
}

}  // namespace
}  // namespace mass_spring_sim

namespace mass_spring_sim {
namespace {

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define MSS_UNDER_SANITIZER 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
#define MSS_UNDER_SANITIZER 1
#endif
#endif

long status_kb(const char* key) {  // a "Key:   N kB" line of /proc/self/status
  std::ifstream f("/proc/self/status");
  std::string line;
  const std::string k = std::string(key) + ":";
  while (std::getline(f, line)) {
    if (line.compare(0, k.size(), k) == 0) return std::stol(line.substr(k.size()));
  }
  return -1;
}

TEST(FastPath, RefusedThreadsFallBackToOneThreadWithTheSameBits) {
#ifdef MSS_UNDER_SANITIZER
  GTEST_SKIP() << "address-space limits and the sanitizers' shadow memory do not mix";
#else
  // A child process whose address space has room for a few 8 MB thread stacks asks for 32
  // threads: the system refuses most of them (std::system_error in the team's constructor).
  // Before, the half-built team's condition variables were destroyed with its threads still
  // waiting on them (measured: the process hung for good; then std::terminate for the joinable
  // threads); now they are joined and the step runs its blocks on one thread: the same bits.
  // The child has 60 s (SIGALRM), so a regression fails here instead of hanging the run.
  World one(model_from_yaml(kHangingCloth));
  ASSERT_TRUE(one.fast_path_active());
  ASSERT_EQ(one.step_n(200), 200);
  const std::uint64_t expected = one.state_hash();

  int fd[2];
  ASSERT_EQ(pipe(fd), 0);
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    close(fd[0]);
    alarm(60);
    World w(model_from_yaml(kHangingCloth));
    const rlim_t limit = static_cast<rlim_t>(status_kb("VmSize") + 40 * 1024) * 1024;
    const rlimit rl{limit, limit};
    if (setrlimit(RLIMIT_AS, &rl) != 0) _exit(3);
    if (!w.set_threads(32)) _exit(4);
    const int steps = w.step_n(200);
    const long threads = status_kb("Threads");
    const std::uint64_t result[3] = {static_cast<std::uint64_t>(steps),
                                     static_cast<std::uint64_t>(threads), w.state_hash()};
    if (write(fd[1], result, sizeof result) != static_cast<ssize_t>(sizeof result)) _exit(5);
    _exit(0);
  }
  close(fd[1]);
  std::uint64_t result[3] = {0, 0, 0};
  const ssize_t got = read(fd[0], result, sizeof result);
  close(fd[0]);
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status)) << "the child died (signal " << WTERMSIG(status) << ")";
  ASSERT_EQ(WEXITSTATUS(status), 0);
  ASSERT_EQ(got, static_cast<ssize_t>(sizeof result));
  EXPECT_EQ(result[0], 200u);
  EXPECT_EQ(result[1], 1u) << "the threads were not refused: the test proves nothing";
  EXPECT_EQ(result[2], expected);
#endif
}

}  // namespace
}  // namespace mass_spring_sim
