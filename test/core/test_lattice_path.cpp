// The central-difference lattice fast path (lattice_kernel.h) for cubes: which scenes take it,
// which of its 13 spring families a cube stores, that its float forces stay within stated
// tolerances of the double-precision general path (builder's cube, a material cube of springs of
// their own stiffness), that it follows pins, grabs and cuts as the general path does, that a
// batch reports its first non-finite step as single steps do, that it gives the same bits on
// any thread count and any split of its planes (also when ThreadChoice runs the team's blocks
// on one thread), and that steps allocate nothing.
// (FreeCube in test_physics.cpp checks momentum and angular momentum on it: the default path.)
#include <gtest/gtest.h>

#include <cstdio>
#include <string>
#include <utility>

#include "alloc_counter.h"
#include "fast_path/lattice_kernel.h"
#include "test_util.h"

namespace mass_spring_sim {
namespace {

using test::model_from_yaml;

// A block of 4 x 3 x 5 cells of 0.1 m (5 x 4 x 6 nodes, planes of 20), every spring family,
// hanging from two corners of its top plane (nodes 100 and 104), falling and swinging.
const char* kHangingBlock = R"(
environment_damping: 0.5
bodies:
  - {name: b, type: cube, cells: [4, 3, 5], size: [0.4, 0.3, 0.5], origin: [0, 0, 1], mass: 1.0,
     stiffness: 2000, damping: 0.1, edges: true, face_diagonals: true,
     space_diagonals: {stiffness: 1000}, pinned: [100, 104]})";

std::string block_with(const std::string& families) {
  return "bodies: [{name: b, type: cube, cells: [4, 3, 5], size: [0.4, 0.3, 0.5], mass: 1.0,"
         " stiffness: 2000, " +
         families + "}]";
}

double max_displacement(const World& w) {
  return (w.state().x - w.model().initial_positions).colwise().norm().maxCoeff();
}

TEST(LatticePath, TakenForCubeLatticesOnly) {
  EXPECT_TRUE(World(model_from_yaml(kHangingBlock)).fast_path_active());
  // The name /diagnostics shows (step path).
  EXPECT_STREQ(World(model_from_yaml(kHangingBlock)).step_path(), "lattice fast path");
  EXPECT_STREQ(World(model_from_yaml("bodies: [{name: c, type: cloth, rows: 4, cols: 5, mass: 0.1,"
                                     " stiffness: 100}]")).step_path(),
               "grid fast path");
  World rk4(model_from_yaml(kHangingBlock));
  rk4.set_integrator(IntegratorType::kRk4);
  EXPECT_STREQ(rk4.step_path(), "general");
  // The families a cube stores: edges (1,0,0), (0,1,0) in a plane and (0,0,1) across; face
  // diagonals 2 in a plane and 4 across; space diagonals 4 across.
  const auto families = [](const std::string& yaml) {
    const Model m = model_from_yaml(yaml);
    LatticeKernel k;
    EXPECT_TRUE(k.build(m, m.springs)) << yaml;
    return k.active() ? k.families(0) : -1;
  };
  EXPECT_EQ(families(kHangingBlock), 13);
  EXPECT_EQ(families(block_with("edges: true, face_diagonals: false, space_diagonals: false")), 3);
  EXPECT_EQ(families(block_with("edges: false, face_diagonals: true, space_diagonals: false")), 6);
  EXPECT_EQ(families(block_with("edges: false, face_diagonals: false, space_diagonals: true")), 4);
  EXPECT_FALSE(World(model_from_yaml("fast_path: false\n" + std::string(kHangingBlock)))
                   .fast_path_active());
  // A cube beside a cloth or a rope: neither fast path holds every body.
  EXPECT_FALSE(World(model_from_yaml(
      "bodies: [{name: b, type: cube, cells: [2, 2, 2], size: [0.1, 0.1, 0.1], mass: 1,"
      " stiffness: 100}, {name: c, type: cloth, rows: 4, cols: 5, mass: 0.1, stiffness: 100,"
      " origin: [0, 0, 2]}]")).fast_path_active());
  EXPECT_FALSE(World(model_from_yaml(
      "bodies: [{name: b, type: cube, cells: [2, 2, 2], size: [0.1, 0.1, 0.1], mass: 1,"
      " stiffness: 100}, {name: r, type: rope, nodes: 3, node_mass: 0.1, stiffness: 10,"
      " start: [0, 0, 2], end: [1, 0, 2]}]")).fast_path_active());
  // A spring off the lattice's offsets (two planes apart), or a second spring in a slot.
  Model m = model_from_yaml(kHangingBlock);
  LatticeKernel k;
  Springs far = m.springs;
  far.add(0, 40, 100.0, 0.0, 0.2, SpringFamily::kEdge);
  EXPECT_FALSE(k.build(m, far));
  EXPECT_FALSE(k.active());
  Springs twice = m.springs;
  twice.add(twice.i[0], twice.j[0], 100.0, 0.0, 0.1, SpringFamily::kEdge);
  EXPECT_FALSE(k.build(m, twice));
  EXPECT_TRUE(k.build(m, m.springs));
  // Cut springs leave empty slots: still the lattice.
  World w(model_from_yaml(kHangingBlock));
  int removed = 0;
  ASSERT_TRUE(w.cut("b", {57}, &removed));
  EXPECT_GT(removed, 0);
  EXPECT_TRUE(w.fast_path_active());
}

TEST(LatticePath, UniformFamiliesKeepOneValueAndFloatOffsets) {
  // The builder's families have one k and d each and rest lengths a float offset from one
  // double (spring_row.h): 4 bytes a slot per family stored, the plane buffers the same for
  // any family count. 10 families fewer: 10 x (120 nodes + 16 slots of padding) x 4 bytes.
  const Model all = model_from_yaml(kHangingBlock);
  const Model edges =
      model_from_yaml(block_with("edges: true, face_diagonals: false, space_diagonals: false"));
  LatticeKernel a, e;
  ASSERT_TRUE(a.build(all, all.springs));
  ASSERT_TRUE(e.build(edges, edges.springs));
  EXPECT_EQ(a.bytes() - e.bytes(), 10u * (120 + 16) * 4);
}

// Lattice and general path side by side on `m` for `steps` steps at the lattice world's time
// step: (max |dx| between them [m], max displacement of the general path [m]).
std::pair<double, double> against_general_path(const Model& m, int steps) {
  World d(m), f(m);
  d.set_fast_path(false);
  EXPECT_FALSE(d.fast_path_active());
  EXPECT_TRUE(f.fast_path_active());
  EXPECT_EQ(d.time_step_s(), f.time_step_s());
  for (World* w : {&d, &f}) EXPECT_EQ(w->step_n(steps), steps);
  return {(d.state().x - f.state().x).cwiseAbs().maxCoeff(), max_displacement(d)};
}

TEST(LatticePath, FloatForcesStayCloseToTheDoublePath) {
  // The block falls from its two corners and swings (0.25 s). A material cube (Young's modulus:
  // springs on the faces of the block get a share of the stiffness, so no family is uniform)
  // pressed between nothing, started with a spin.
  const auto [dx, disp] = against_general_path(model_from_yaml(kHangingBlock), 2000);
  std::printf("  hanging block, 2000 steps: lattice %.3g m from the double path, of moves up to "
              "%.3g m\n", dx, disp);
  EXPECT_GT(disp, 0.05);
  EXPECT_LT(dx, 1e-6 * disp);
  Model material = model_from_yaml(R"(
gravity: [0, 0, 0]
bodies:
  - {name: m, type: cube, cells: [3, 3, 3], size: [0.09, 0.09, 0.09], density: 1000,
     youngs_modulus: 5.0e4, damping_ratio: 0.05})");
  // Its masses are lumped by volume (builders.cpp, material_cube): no single 1/m, the kernel
  // reads each node's. Corner (0, 0, 0) rho V_cell / 8, inner node (1, 1, 1) = 21 rho V_cell.
  ASSERT_DOUBLE_EQ(material.mass[0], 1000 * 0.03 * 0.03 * 0.03 / 8);
  ASSERT_DOUBLE_EQ(material.mass[21], 1000 * 0.03 * 0.03 * 0.03);
  for (int i = 0; i < material.node_count(); ++i) {
    material.initial_velocities.col(i) = Eigen::Vector3d(0.0, 0.0, 20.0).cross(
        material.initial_positions.col(i) - Eigen::Vector3d(0.045, 0.045, 0.045));
  }
  const auto [mdx, mdisp] = against_general_path(material, 2000);
  std::printf("  spinning material cube, 2000 steps: lattice %.3g m from the double path, of "
              "moves up to %.3g m\n", mdx, mdisp);
  EXPECT_GT(mdisp, 0.01);
  EXPECT_LT(mdx, 1e-6 * mdisp);
  // The same cube with its mass spread evenly moves measurably otherwise: the bound above is
  // one the per-node masses had to meet.
  Model even = material;
  for (int i = 0; i < even.node_count(); ++i) {
    even.mass[i] = 1000 * 0.09 * 0.09 * 0.09 / even.node_count();
    even.inv_mass[i] = 1.0 / even.mass[i];
  }
  World lumped(material), evenly(even);
  ASSERT_TRUE(lumped.fast_path_active() && evenly.fast_path_active());
  ASSERT_TRUE(evenly.set_time_step(lumped.time_step_s()));
  for (World* w : {&lumped, &evenly}) ASSERT_EQ(w->step_n(2000), 2000);
  const double apart = (lumped.state().x - evenly.state().x).cwiseAbs().maxCoeff();
  std::printf("  the same cube lumped evenly: %.3g m from the volume-lumped one\n", apart);
  EXPECT_GT(apart, 1e-3 * mdisp);
}

TEST(LatticePath, PinsGrabsAndCutsAsTheDoublePath) {
  const Model m = model_from_yaml(kHangingBlock);
  World d(m), f(m);
  d.set_fast_path(false);
  const Eigen::Vector3d grab_target = d.state().x.col(12) + Eigen::Vector3d(0.0, 0.05, -0.02);
  const Eigen::Vector3d pin_target = d.state().x.col(100) + Eigen::Vector3d(-0.02, 0.0, 0.01);
  for (World* w : {&d, &f}) {
    int removed = 0;
    ASSERT_TRUE(w->cut("b", {57, 58}, &removed));
    ASSERT_TRUE(w->grab("b", 12, grab_target));
    ASSERT_TRUE(w->pin("b", {100}, true, {pin_target}));
    ASSERT_EQ(w->fast_path_active(), w == &f);
    ASSERT_EQ(w->step_n(500), 500);
  }
  EXPECT_EQ(f.state().x.col(12), grab_target);
  EXPECT_EQ(f.state().x.col(100), pin_target);
  EXPECT_EQ(f.state().x.col(57), d.state().x.col(57));  // cut nodes stay where they were
  const double dx = (d.state().x - f.state().x).cwiseAbs().maxCoeff();
  std::printf("  pins, grab and cut, 500 steps: lattice %.3g m from the double path\n", dx);
  EXPECT_LT(dx, 1e-6);
  EXPECT_LT((d.state().v - f.state().v).cwiseAbs().maxCoeff(), 1e-4);
}

TEST(LatticePath, ABatchReportsItsFirstNonFiniteStepAsSingleStepsDo) {
  // A step a million times the critical one overflows within a few steps, before any energy
  // check: the batch must report the step of the first non-finite position, as step() does.
  const auto blow_up = [](bool batches) {
    World w(model_from_yaml(kHangingBlock));
    EXPECT_TRUE(w.fast_path_active());
    EXPECT_EQ(w.step_n(40), 40);
    EXPECT_TRUE(w.set_time_step(1e6 * w.critical_time_step_s()));
    int good = 0;
    if (batches) {
      good = w.step_n(1000);
    } else {
      while (good < 1000 && w.step()) ++good;
    }
    return std::make_pair(good, w.instability().step);
  };
  const auto [good, at] = blow_up(false);
  ASSERT_LT(good, 1000);
  EXPECT_EQ(at, 40 + good + 1);
  EXPECT_NE(at % 32, 0) << at;  // not at a check: the non-finite position stopped it
  EXPECT_EQ(blow_up(true), std::make_pair(good, at));
}

TEST(LatticePath, StepsAllocateNothing) {
  // On one thread and on the team of two (a batch of 1000 steps runs on the team: ThreadChoice
  // first tries one thread after 1024).
  for (int threads : {1, 2}) {
    const std::size_t at_start = test::allocation_count();
    World w(model_from_yaml(kHangingBlock));
    ASSERT_GT(test::allocation_count(), at_start + 10);  // the counter counts
    ASSERT_TRUE(w.set_threads(threads));
    ASSERT_TRUE(w.fast_path_active());
    w.step_n(10);
    const std::size_t before = test::allocation_count();
    w.step_n(1000);
    EXPECT_EQ(test::allocation_count() - before, 0u) << threads;
    EXPECT_EQ(w.threads_in_use(), threads);
  }
}

// kHangingBlock after a scripted run (test_util.h) on `threads` threads: a cut, a grab of a node
// in the bottom plane, a pin of the top plane moved, the grab moved.
World scripted_run(int threads, bool batches) {
  const test::Script script{"b", {57, 58}, 12, 100, Eigen::Vector3d(0.0, 0.05, -0.02),
                            Eigen::Vector3d(-0.02, 0.0, 0.01), Eigen::Vector3d(0.03, 0.0, 0.0)};
  World w = test::scripted_run(kHangingBlock, script, threads, batches);
  EXPECT_EQ(w.threads_in_use(), threads);
  return w;
}

TEST(LatticePath, BitIdenticalOnAnyThreadCount) {
  // The planes split into one block per thread, each updated in place once its neighbours have
  // read what they need (lattice_kernel.h): the same bits as one step() at a time on one thread,
  // with pins, grabs and cuts, on 2 and 3 threads (6 planes: blocks of 3 and of 2), in batches
  // and in single steps.
  const World reference = scripted_run(1, false);
  EXPECT_GT(max_displacement(reference), 0.05);  // it moved
  for (int threads : {1, 2, 3}) {
    for (bool batches : {false, true}) {
      const World w = scripted_run(threads, batches);
      EXPECT_EQ(w.state().step, 300) << threads << batches;
      EXPECT_EQ(w.state().x, reference.state().x) << threads << batches;
      EXPECT_EQ(w.state().x_prev, reference.state().x_prev) << threads << batches;
      EXPECT_EQ(w.state().v, reference.state().v) << threads << batches;
      EXPECT_EQ(w.state_hash(), reference.state_hash()) << threads << batches;
      EXPECT_EQ(w.instability_events(), 0);
    }
  }
}

TEST(LatticePath, BitIdenticalOnAnyThreadCountWithMassesLumpedByVolume) {
  // kHangingBlock's lattice as a material cube given a density: its nodes weigh their share of
  // the volume (builders.cpp, material_cube), and each block of planes reads its nodes' own
  // 1/m. The same script: the same bits on 1, 2 and 3 threads, in batches and single steps.
  const char* scene = R"(
environment_damping: 0.5
bodies:
  - {name: b, type: cube, cells: [4, 3, 5], size: [0.4, 0.3, 0.5], origin: [0, 0, 1],
     youngs_modulus: 2.0e4, density: 20, damping: 0.1, pinned: [100, 104]})";
  ASSERT_DOUBLE_EQ(model_from_yaml(scene).mass[0], 20 * 0.001 / 8);  // a corner: V_cell / 8
  const test::Script script{"b", {57, 58}, 12, 100, Eigen::Vector3d(0.0, 0.05, -0.02),
                            Eigen::Vector3d(-0.02, 0.0, 0.01), Eigen::Vector3d(0.03, 0.0, 0.0)};
  const World reference = test::scripted_run(scene, script, 1, false);
  EXPECT_GT(max_displacement(reference), 0.05);
  for (int threads : {1, 2, 3}) {
    for (bool batches : {false, true}) {
      const World w = test::scripted_run(scene, script, threads, batches);
      EXPECT_EQ(w.threads_in_use(), threads);
      EXPECT_EQ(w.state().x, reference.state().x) << threads << batches;
      EXPECT_EQ(w.state().v, reference.state().v) << threads << batches;
      EXPECT_EQ(w.state_hash(), reference.state_hash()) << threads << batches;
    }
  }
}

TEST(LatticePath, TheTeamsBlocksOnOneThreadGiveTheSameBits) {
  // ThreadChoice tries one thread for 64 steps after the first 1024 (thread_choice.h): the
  // team's three blocks then run one after the other on the calling thread, each prepared
  // before any is swept. Steps 1024 to 1087 run so; the same bits as one thread throughout.
  World one(model_from_yaml(kHangingBlock)), three(model_from_yaml(kHangingBlock));
  ASSERT_TRUE(three.set_threads(3));
  ASSERT_EQ(three.step_n(1000), 1000);
  EXPECT_EQ(three.threads_in_use(), 3);
  ASSERT_EQ(three.step_n(60), 60);  // to step 1060: in the trial
  EXPECT_EQ(three.threads_in_use(), 1);
  ASSERT_EQ(three.step_n(140), 140);
  ASSERT_EQ(one.step_n(1200), 1200);
  EXPECT_GT(max_displacement(one), 0.05);
  EXPECT_EQ(three.state().x, one.state().x);
  EXPECT_EQ(three.state().x_prev, one.state().x_prev);
  EXPECT_EQ(three.state().v, one.state().v);
}

TEST(LatticePath, BitIdenticalOnAnyPlaneSplit) {
  // RowBalance moves the block boundaries between batches by the threads' measured speeds: a
  // lopsided split, a block of one plane, and the moves the team's own timings make give the
  // same bits as one block on this thread. 6 planes.
  World w(model_from_yaml(kHangingBlock));
  ASSERT_TRUE(w.fast_path_active());
  StepParams params;
  params.dt_s = w.time_step_s();
  params.environment_damping_per_s = 0.5;
  params.spring_damping = true;
  params.gravity_m_per_s2 = Eigen::Vector3d(0.0, 0.0, -9.81);
  params.threads = 1;
  StepParams params3 = params;
  params3.threads = 3;
  Matrix3Xd x1 = w.state().x, p1 = w.state().x_prev, v1 = w.state().v;
  Matrix3Xd x3 = x1, p3 = p1, v3 = v1;
  LatticeKernel one, three;
  ASSERT_TRUE(one.build(w.model(), w.active_springs()));
  ASSERT_TRUE(three.build(w.model(), w.active_springs()));
  one.make_blocks(1);
  three.make_blocks(3);
  EXPECT_EQ(three.block_planes(0), std::make_pair(0, 2));  // even shares: round(2), round(4)
  EXPECT_EQ(three.block_planes(1), std::make_pair(2, 4));
  EXPECT_EQ(three.block_planes(2), std::make_pair(4, 6));
  const double lopsided[3] = {0.6, 0.1, 0.3}, thin[3] = {0.1, 0.001, 0.899};
  three.set_plane_shares(lopsided);
  EXPECT_EQ(three.block_planes(0), std::make_pair(0, 4));  // round(3.6), round(4.2)
  EXPECT_EQ(three.block_planes(1), std::make_pair(4, 5));  // at least one plane
  EXPECT_EQ(three.block_planes(2), std::make_pair(5, 6));
  for (int i = 0; i < 400; i += 20) {
    if (i == 200) {
      three.set_plane_shares(thin);
      EXPECT_EQ(three.block_planes(0), std::make_pair(0, 1));
      EXPECT_EQ(three.block_planes(1), std::make_pair(1, 2));
    }
    ASSERT_EQ(one.step_n(w.model(), params, x1, p1, v1, 20, GridKernel::Prescribe()), 20);
    ASSERT_EQ(three.step_n(w.model(), params3, x3, p3, v3, 20, GridKernel::Prescribe()), 20);
    EXPECT_EQ(three.last_step_threads(), 3);
  }
  EXPECT_GT((x1 - w.state().x).cwiseAbs().maxCoeff(), 1e-3);  // it fell (no pins held here)
  EXPECT_EQ(x3, x1);
  EXPECT_EQ(p3, p1);
  EXPECT_EQ(v3, v1);
}

}  // namespace
}  // namespace mass_spring_sim
