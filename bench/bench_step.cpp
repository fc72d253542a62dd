// Step benchmarks (first-class programs, never run by the tests). One program, one run:
//   ours_cd/...            World::step (central difference) on cloths and cubes (the grid and
//                          the lattice fast path, see fast_path counter)
//   ours_cd_general/...    the same cloths and cubes on the general double-precision path
//   ours_cd_2t/..., ours_cd_1t_wall/...   two threads and its one-thread twin, wall clock (the
//                          cloths, and cubes of 8^3 to 32^3 cells)
//   ours_<integrator>/...  the rest of the integrator ladder, each at its automatic step
//   probe_f32/..., probe_f64/...   the limit probe (probe_kernel.h), 1 and 2 threads
//   ours_cd_beside/..., probe_f32_beside/...   one thread's step while an independent copy runs
//                          on the other core: what two cores give two copies of the work
//   bullet_.../...         Bullet 3.24 on the same cloth (bullet_peer.h)
// Single-thread runs are timed in thread CPU time (robust when other jobs share the cores);
// the two-thread probe and its one-thread twin (*_1t_wall) in wall-clock time.
// Before the benchmarks it checks that the contenders integrate the same system (the probe in
// double against World, float against double, 2 threads against 1, Bullet's cloth moves), and
// after them it prints the ratios from this run. Counters: ns_per_spring_step, steps_per_s,
// springs; items processed = springs x steps.
//
//   mss_bench_step [--benchmark_filter=...] [--benchmark_out=f.json --benchmark_out_format=json]
//                  [--no_checks] [--rounds_out=rounds.csv]
#include <benchmark/benchmark.h>

#include <pthread.h>
#include <sched.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <memory>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include "bench_scenes.h"
#include "bullet_peer.h"
#include "probe_kernel.h"

namespace mss = mass_spring_sim;
using mss::bench::BulletCloth;
using mss::bench::BulletMode;
using mss::bench::ClothSpec;
using mss::bench::Probe;
using mss::bench::ProbePrecision;

namespace {

const std::vector<int> kClothSizes = {32, 64, 128, 256, 512};
const std::vector<int> kCubeSizes = {8, 16};
// Cubes stepped on one and on two threads (wall clock); 32^3 where two threads pay most.
const std::vector<int> kCubeThreadSizes = {8, 16, 32};
const std::vector<int> kBulletSizes = {32, 64, 128};

ClothSpec cloth_spec(int n) {
  ClothSpec s;
  s.rows = n;
  s.cols = n;
  return s;
}

// Worlds are built once per size and kept: benchmark calls a function several times while it
// picks the iteration count, and a 512^2 build takes a while.
// Each integrator of the ladder runs at its own automatic time step (World::set_integrator).
mss::World& cloth_world(int n, mss::IntegratorType type = mss::IntegratorType::kCentralDifference) {
  static std::map<std::pair<int, int>, std::unique_ptr<mss::World>> cache;
  auto& w = cache[{n, static_cast<int>(type)}];
  if (!w) {
    w.reset(new mss::World(mss::bench::make_world(mss::bench::cloth_yaml(cloth_spec(n)))));
    if (type != mss::IntegratorType::kCentralDifference) w->set_integrator(type);
  }
  return *w;
}

// The same cloth stepped on two threads (World::set_threads; bit-identical to one thread).
mss::World& cloth_world_2t(int n) {
  static std::map<int, std::unique_ptr<mss::World>> cache;
  auto& w = cache[n];
  if (!w) {
    w.reset(new mss::World(mss::bench::make_world(mss::bench::cloth_yaml(cloth_spec(n)))));
    if (!w->set_threads(2)) std::abort();
  }
  return *w;
}

// The same cloth on the general double-precision path (World::set_fast_path(false)).
mss::World& cloth_world_general(int n) {
  static std::map<int, std::unique_ptr<mss::World>> cache;
  auto& w = cache[n];
  if (!w) {
    w.reset(new mss::World(mss::bench::make_world(mss::bench::cloth_yaml(cloth_spec(n)))));
    w->set_fast_path(false);
  }
  return *w;
}

// Further independent Worlds of the same cloth: copy 0 runs beside (Beside below), and in the
// interleaved rounds copy 0 is pinned to vCPU 0 and copy 1 to vCPU 1.
mss::World& cloth_world_twin(int n, int copy = 0) {
  static std::map<std::pair<int, int>, std::unique_ptr<mss::World>> cache;
  auto& w = cache[{n, copy}];
  if (!w) w.reset(new mss::World(mss::bench::make_world(mss::bench::cloth_yaml(cloth_spec(n)))));
  return *w;
}

mss::World& cube_world(int n, mss::IntegratorType type = mss::IntegratorType::kCentralDifference,
                       bool fast_path = true, int threads = 1) {
  static std::map<std::tuple<int, int, bool, int>, std::unique_ptr<mss::World>> cache;
  auto& w = cache[{n, static_cast<int>(type), fast_path, threads}];
  if (!w) {
    w.reset(new mss::World(mss::bench::make_world(mss::bench::cube_yaml(n))));
    if (type != mss::IntegratorType::kCentralDifference) w->set_integrator(type);
    w->set_fast_path(fast_path);
    if (!w->set_threads(threads)) std::abort();
  }
  return *w;
}

// The rest of the ladder (central difference, the main subject, runs on every size).
const std::vector<mss::IntegratorType> kLadder = {
    mss::IntegratorType::kSymplecticEuler, mss::IntegratorType::kVelocityVerlet,
    mss::IntegratorType::kRk4, mss::IntegratorType::kImplicitEuler,
    mss::IntegratorType::kProjectiveDynamics, mss::IntegratorType::kVertexBlockDescent,
    mss::IntegratorType::kBdf2};
const std::vector<int> kLadderClothSizes = {32, 64, 128};

// The large-step rung on the 128^2 cloth at 10x and 100x the central-difference critical step,
// with 1 to 10 iterations (a multigrid correction and a sweep) a step, and 4 sweeps without the
// correction (mss_vbd_convergence says how close each gets to backward Euler):
// ours_vbd_<sweeps>sw/cloth128_<factor>x and ours_vbd_plain_4sw/cloth128_<factor>x.
const std::vector<int> kVbdSweeps = {1, 2, 3, 4, 10};
const std::vector<int> kVbdFactors = {10, 100};
mss::World& vbd_world(int sweeps, int factor, bool multigrid = true) {
  static std::map<std::tuple<int, int, bool>, std::unique_ptr<mss::World>> cache;
  auto& w = cache[{sweeps, factor, multigrid}];
  if (!w) {
    w.reset(new mss::World(mss::bench::make_world(
        "vbd_iterations: " + std::to_string(sweeps) + "\nvbd_multigrid: " +
        (multigrid ? "true" : "false") + "\n" + mss::bench::cloth_yaml(cloth_spec(128)))));
    const double dt_cr = w->critical_time_step_s();
    w->set_integrator(mss::IntegratorType::kVertexBlockDescent);
    if (!w->set_time_step(factor * dt_cr)) std::abort();
  }
  return *w;
}

std::unique_ptr<Probe> make_probe(ProbePrecision p, int n, const mss::World& w) {
  const ClothSpec s = cloth_spec(n);
  return mss::bench::make_grid_probe(p, n, n, s.mass_kg / (n * n), s.stiffness_n_per_m,
                                     s.damping_n_s_per_m, s.gravity_m_per_s2, w.time_step_s(),
                                     w.state().x.data(), w.state().x_prev.data());
}

Probe& probe(ProbePrecision p, int n) {
  static std::map<std::pair<int, int>, std::unique_ptr<Probe>> cache;
  auto& pr = cache[{n, static_cast<int>(p)}];
  if (!pr) pr = make_probe(p, n, cloth_world(n));
  return *pr;
}

// A second, independent probe of the same cloth, for Beside.
Probe& probe_twin(ProbePrecision p, int n) {
  static std::map<std::pair<int, int>, std::unique_ptr<Probe>> cache;
  auto& pr = cache[{n, static_cast<int>(p)}];
  if (!pr) pr = make_probe(p, n, cloth_world_twin(n));
  return *pr;
}

BulletCloth& bullet(int n, BulletMode mode) {
  static std::map<std::pair<int, int>, std::unique_ptr<BulletCloth>> cache;
  auto& b = cache[{n, static_cast<int>(mode)}];
  if (!b) b.reset(new BulletCloth(cloth_spec(n), cloth_world(n).time_step_s(), mode));
  return *b;
}

// `steps` steps in all (default: one an iteration).
void set_counters(benchmark::State& state, long springs, long steps = -1) {
  if (steps < 0) steps = static_cast<long>(state.iterations());
  state.SetItemsProcessed(steps * springs);
  state.counters["springs"] = static_cast<double>(springs);
  // Rate of (springs x steps / 1e9), inverted: seconds / (springs x steps) x 1e9 = ns.
  state.counters["ns_per_spring_step"] = benchmark::Counter(
      static_cast<double>(springs) * static_cast<double>(steps) / 1e9,
      benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  state.counters["steps_per_s"] =
      benchmark::Counter(static_cast<double>(steps), benchmark::Counter::kIsRate);
}

// Steps as the node does (World::step_n up to each blow-up check): an iteration runs the steps
// up to the next check, 32 after the first. A world that blows up at its automatic step fails
// the benchmark: rolled back over and over, it would be timed doing a fraction of the work
// (velocity Verlet on the 128^2 cloth was, at "8.55 ns", until its critical step took its
// predictor damping into account).
void bm_world(benchmark::State& state, mss::World* w) {
  const int events_before = w->instability_events();
  long steps = 0;
  for (auto _ : state) {
    const int n = w->steps_to_check();
    const int good = w->step_n(n);
    steps += good < n ? good + 1 : n;  // the unstable step ran too
    benchmark::ClobberMemory();
  }
  set_counters(state, w->active_springs().size(), steps);
  const int events = w->instability_events() - events_before;
  state.counters["instability_events"] = events;
  if (events > 0) {
    state.SkipWithError(("unstable at its automatic step: " + std::to_string(events) +
                         " instability events")
                            .c_str());
  }
  state.counters["dt_s"] = w->time_step_s();
  state.counters["fast_path"] = w->fast_path_active() ? 1.0 : 0.0;
}

void bm_probe(benchmark::State& state, ProbePrecision precision, int n, int threads) {
  Probe& p = probe(precision, n);
  for (auto _ : state) {
    if (threads == 2) {
      p.step_two_threads();
    } else {
      p.step();
    }
    benchmark::ClobberMemory();
  }
  p.stop_two_threads();  // its spinning worker would take a core from the benchmarks after it
  set_counters(state, p.spring_count());
}

// What two cores give. While it lives, a thread of its own calls `step` in a loop: an
// independent copy of the benchmarked step, with its own data and no barrier, on the other core.
// A benchmark timed beside it (wall clock) gives s2, one copy's step time beside the other; its
// one-thread twin (*_1t_wall) gives s1 alone. The pair does 2 s1 / s2 times the work of one
// thread. A split of one step over the two threads shares those cores, caches and memory and
// adds its barriers and the moves of boundary rows between the cores, so it gains less, except
// where halving the working set lets it fit the caches better (512^2).
class Beside {
 public:
  template <typename Step>
  explicit Beside(Step step)
      : thread_([this, step] {
          while (!stop_.load(std::memory_order_relaxed)) {
            steps_.fetch_add(step(), std::memory_order_relaxed);  // step() returns its steps
          }
        }) {}
  ~Beside() {
    stop_.store(true);
    thread_.join();
  }
  long steps() const { return steps_.load(); }

 private:
  std::atomic<bool> stop_{false};
  std::atomic<long> steps_{0};
  std::thread thread_;  // last: it starts once the flags exist
};

void bm_world_beside(benchmark::State& state, int n) {
  mss::World& other = cloth_world_twin(n);
  // In pieces up to each blow-up check, as bm_world steps the timed copy.
  Beside beside([&other] { return other.step_n(other.steps_to_check()); });
  bm_world(state, &cloth_world(n));
  state.counters["beside_steps"] = static_cast<double>(beside.steps());
}

void bm_probe_beside(benchmark::State& state, int n) {
  Probe& other = probe_twin(ProbePrecision::kFloat, n);
  Beside beside([&other] {
    other.step();
    return 1;
  });
  bm_probe(state, ProbePrecision::kFloat, n, 1);
  state.counters["beside_steps"] = static_cast<double>(beside.steps());
}

void bm_bullet(benchmark::State& state, int n, BulletMode mode) {
  BulletCloth& b = bullet(n, mode);
  for (auto _ : state) {
    b.step();
    benchmark::ClobberMemory();
  }
  set_counters(state, b.spring_count());
  bool finite = true;
  state.counters["max_displacement_m"] = b.max_displacement_m(&finite);
  if (!finite) state.SkipWithError("Bullet cloth became non-finite");
}

// ---------------------------------------------------------------------------------------------
// Checks: the contenders integrate the same system, and Bullet's cloth really moves.

double max_diff_to_world(const Probe& p, const mss::World& w) {
  double d = 0.0;
  for (int i = 0; i < p.node_count(); ++i) {
    for (int c = 0; c < 3; ++c) {
      d = std::max(d, std::abs(p.position(i, c) - w.state().x(c, i)));
    }
  }
  return d;
}

double max_displacement(const mss::World& w) {
  return (w.state().x - w.model().initial_positions).colwise().norm().maxCoeff();
}

// What the checks found wrong (printed as NO / OFF / DOES NOT MOVE); main() fails the run then:
// figures of a wrong or frozen step are not figures.
int g_failed_checks = 0;
const char* verdict(bool ok, const char* yes, const char* no) {
  if (!ok) ++g_failed_checks;
  return ok ? yes : no;
}

// Pins the calling thread to one vCPU while it lives, then gives it back the affinity it had.
class PinnedTo {
 public:
  explicit PinnedTo(int cpu) {
    restore_ = pthread_getaffinity_np(pthread_self(), sizeof saved_, &saved_) == 0;
    cpu_set_t s;
    CPU_ZERO(&s);
    CPU_SET(cpu, &s);
    ok_ = pthread_setaffinity_np(pthread_self(), sizeof s, &s) == 0;
  }
  ~PinnedTo() {
    if (restore_) pthread_setaffinity_np(pthread_self(), sizeof saved_, &saved_);
  }
  PinnedTo(const PinnedTo&) = delete;
  PinnedTo& operator=(const PinnedTo&) = delete;
  bool ok() const { return ok_; }

 private:
  cpu_set_t saved_;
  bool restore_ = false, ok_ = false;
};

// What a cache line costs to move between the two cores: one thread on cpu 0 and one on cpu 1
// pass a counter back and forth (each waits for the other's store). A split step pays this for
// every line of a boundary row that a neighbouring block reads and its owner then overwrites.
// Median ns of 5 runs of 20 000 round trips; the calling thread's own affinity is restored
// afterwards.
double core_round_trip_ns() {
  std::vector<double> runs;
  for (int run = 0; run < 5; ++run) {
    alignas(128) std::atomic<long> ball{0};
    const long n = 20000;
    std::atomic<bool> ready{false};
    std::thread other([&] {
      const PinnedTo on_1(1);
      ready.store(true);
      for (long i = 0; i < n; ++i) {
        while (ball.load(std::memory_order_acquire) != 2 * i + 1) {
        }
        ball.store(2 * i + 2, std::memory_order_release);
      }
    });
    const PinnedTo on_0(0);
    while (!ready.load()) {
    }
    const auto start = std::chrono::steady_clock::now();
    for (long i = 0; i < n; ++i) {
      ball.store(2 * i + 1, std::memory_order_release);
      while (ball.load(std::memory_order_acquire) != 2 * i + 2) {
      }
    }
    const auto end = std::chrono::steady_clock::now();
    other.join();
    runs.push_back(std::chrono::duration<double, std::nano>(end - start).count() / n);
  }
  std::sort(runs.begin(), runs.end());
  return runs[runs.size() / 2];
}

// One thread's step of the 128^2 cloth on each vCPU in turn (wall clock, median of 5 blocks of
// 200 steps, the same world): a split step waits for its slower thread, and the two vCPUs of
// this virtual machine have differed by up to 29 %, by the minute. The calling thread's own
// affinity is restored afterwards.
std::vector<double> step_us_per_cpu(int cpus) {
  std::vector<double> us;
  mss::World w = mss::bench::make_world(mss::bench::cloth_yaml(cloth_spec(128)));
  w.step_n(100);
  for (int cpu = 0; cpu < cpus; ++cpu) {
    const PinnedTo on(cpu);
    if (!on.ok()) {
      us.push_back(std::nan(""));
      continue;
    }
    std::vector<double> blocks;
    for (int b = 0; b < 5; ++b) {
      const auto start = std::chrono::steady_clock::now();
      w.step_n(200);
      blocks.push_back(
          std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - start)
              .count() / 200);
    }
    std::sort(blocks.begin(), blocks.end());
    us.push_back(blocks[blocks.size() / 2]);
  }
  return us;
}

void run_checks() {
  std::printf("== checks (same physics; numbers are positions in m) ==\n");
  {
    // Probe in double against World: same cloth, same dt, same start, 500 steps.
    const int n = 32;
    mss::World w = mss::bench::make_world(mss::bench::cloth_yaml(cloth_spec(n)));
    auto p64 = make_probe(ProbePrecision::kDouble, n, w);
    auto p32 = make_probe(ProbePrecision::kFloat, n, w);
    const int steps = 2000;
    for (int k = 0; k < steps; ++k) {
      w.step();
      p64->step();
      p32->step();
    }
    std::printf(
        "cloth %dx%d, dt %.3g s, %d steps (%.3g s): World max displacement %.6f; "
        "|probe_f64 - World| max %.3g; |probe_f32 - World| max %.3g\n",
        n, n, w.time_step_s(), steps, steps * w.time_step_s(), max_displacement(w),
        max_diff_to_world(*p64, w), max_diff_to_world(*p32, w));
  }
  {
    // Float against double on 128^2, and 2 threads against 1 (must be bitwise equal).
    const int n = 128;
    const mss::World& w = cloth_world(n);
    auto a64 = make_probe(ProbePrecision::kDouble, n, w);
    auto a32 = make_probe(ProbePrecision::kFloat, n, w);
    auto b32 = make_probe(ProbePrecision::kFloat, n, w);
    const int steps = 2000;
    for (int k = 0; k < steps; ++k) {
      a64->step();
      a32->step();
      b32->step_two_threads();
    }
    double d_float = 0.0, disp = 0.0;
    bool same = true;
    for (int i = 0; i < a64->node_count(); ++i) {
      double dd = 0.0;
      for (int c = 0; c < 3; ++c) {
        d_float = std::max(d_float, std::abs(a32->position(i, c) - a64->position(i, c)));
        const double u = a64->position(i, c) - w.model().initial_positions(c, i);
        dd += u * u;
        if (a32->position(i, c) != b32->position(i, c)) same = false;
      }
      disp = std::max(disp, std::sqrt(dd));
    }
    std::printf(
        "cloth %dx%d, %d steps: probe_f64 max displacement %.6f; |probe_f32 - probe_f64| max "
        "%.3g (%.2g of it); 2 threads == 1 thread bitwise: %s\n",
        n, n, steps, disp, d_float, d_float / disp, verdict(same, "yes", "NO"));
  }
  {
    // Our fast path against the general double-precision path (float forces, 128^2): positions
    // during the fall, before the chaotic swing amplifies rounding (test_fast_path.cpp).
    const int n = 128, steps = 1000;
    mss::World f = mss::bench::make_world(mss::bench::cloth_yaml(cloth_spec(n)));
    mss::World d = mss::bench::make_world(mss::bench::cloth_yaml(cloth_spec(n)));
    d.set_fast_path(false);
    for (int k = 0; k < steps; ++k) {
      f.step();
      d.step();
    }
    const double dx = (f.state().x - d.state().x).cwiseAbs().maxCoeff();
    std::printf(
        "cloth %dx%d, %d steps (%.3g s): fast path %s, max displacement %.6f; |fast - general| "
        "max %.3g (%.2g of it)\n",
        n, n, steps, steps * f.time_step_s(), verdict(f.fast_path_active(), "on", "OFF"),
        max_displacement(d), dx, dx / max_displacement(d));
  }
  // Our step on two threads against one, `steps` steps of `yaml`: positions, previous positions
  // and velocities bitwise equal?
  const auto two_threads_same = [](const std::string& yaml, int steps, double* displacement) {
    mss::World w1 = mss::bench::make_world(yaml);
    mss::World w2 = mss::bench::make_world(yaml);
    if (!w2.set_threads(2)) std::abort();
    for (int k = 0; k < steps; ++k) {
      w1.step();
      w2.step();
    }
    *displacement = max_displacement(w1);
    return w1.state().x == w2.state().x && w1.state().v == w2.state().v &&
           w1.state().x_prev == w2.state().x_prev;
  };
  for (int n : {128, 256, 512}) {
    // Enough steps for the pins' disturbance (one row per step at most) to cross the block
    // boundary near row n / 2 (RowBalance moves it), so the springs across it carry more than
    // the free fall.
    const int steps = n / 2 + 100;
    double moved = 0.0;
    const bool same = two_threads_same(mss::bench::cloth_yaml(cloth_spec(n)), steps, &moved);
    std::printf("cloth %dx%d, %d steps: ours 2 threads == 1 thread bitwise: %s (max displacement "
                "%.6f)\n",
                n, n, steps, verdict(same, "yes", "NO"), moved);
  }
  for (int n : kCubeThreadSizes) {
    // The lattice fast path (its planes split in two blocks), the benchmark cube under gravity
    // and hung from its node 0: a stress wave crosses every plane within n + 1 steps.
    const int steps = 300;
    std::string yaml = mss::bench::cube_yaml(n);
    yaml.replace(yaml.find("gravity: [0.0, 0.0, 0.0]"), 24, "gravity: [0.0, 0.0, -9.81]");
    yaml += "    pinned: [0]\n";
    double moved = 0.0;
    const bool same = two_threads_same(yaml, steps, &moved);
    std::printf("cube %d^3, %d steps: ours 2 threads == 1 thread bitwise: %s (max displacement "
                "%.6f)\n",
                n, steps, verdict(same, "yes", "NO"), moved);
  }
  for (int n : {32, 64}) {
    mss::World w = mss::bench::make_world(mss::bench::cloth_yaml(cloth_spec(n)));
    const int steps = 2000;
    for (int k = 0; k < steps; ++k) w.step();
    const int mid = (n - 1) * n + n / 2;
    std::printf("cloth %dx%d, %d steps: ours free-edge dz %.6f, max displacement %.6f\n", n, n,
                steps, w.state().x(2, mid) - w.model().initial_positions(2, mid),
                max_displacement(w));
    for (BulletMode mode : {BulletMode::kDeformableExplicit, BulletMode::kDeformableImplicit,
                            BulletMode::kSoftBody}) {
      BulletCloth b(cloth_spec(n), w.time_step_s(), mode);
      int substeps = 0;
      for (int k = 0; k < steps; ++k) substeps += b.step();
      bool finite = true;
      const double d = b.max_displacement_m(&finite);
      std::printf("  %-28s substeps %d, free-edge dz %.6f, max displacement %.6f, finite %s%s\n",
                  mss::bench::bullet_mode_name(mode).c_str(), substeps, b.free_edge_dz_m(), d,
                  verdict(finite, "yes", "NO"), verdict(d >= 1e-4, "", "  <-- DOES NOT MOVE"));
    }
  }
  std::printf("core-to-core round trip: %.0f ns (median of 5; one cache line passed from cpu 0 "
              "to cpu 1 and back)\n", core_round_trip_ns());
  const std::vector<double> per_cpu = step_us_per_cpu(2);
  if (per_cpu.size() == 2) {
    std::printf("one-thread step of the 128^2 cloth by vCPU: cpu 0 %.1f us, cpu 1 %.1f us (cpu 1 / "
                "cpu 0 = %.2f; median of 5 blocks of 200 steps each)\n",
                per_cpu[0], per_cpu[1], per_cpu[1] / per_cpu[0]);
  }
  std::fflush(stdout);
}

// ---------------------------------------------------------------------------------------------
// The two-thread gain, interleaved: ours_cd_1t_wall and ours_cd_2t run seconds apart, and on this
// machine the same one-thread step took 109, 122 and 132 us in three repetitions a few seconds
// apart, so their ratio moves with whatever else the host runs. Here one round is a block of
// steps on one thread, then the same number on two, timed in wall clock; both see the same
// moment of the host, and the median of the rounds' ratios is the gain (p10 and p90 say how
// much the rounds moved). Blocks of about 10 ms of one-thread steps (8 steps at least), 41
// rounds.
//
// Which vCPU the one thread lands on matters as much: the two differ by up to a third, by the
// minute. So each round also steps one thread pinned to vCPU 0 and one pinned to vCPU 1 (each a
// world of its own and a thread of its own, so that no cache moves with a pin). With t0 and t1
// their step times, two threads that split the rows perfectly, with no barrier and no data to
// pass, would step in
// 1 / (1 / t0 + 1 / t1): over the faster vCPU, a gain of at most 1 + min(t0, t1) / max(t0, t1)
// (2 for equal vCPUs). Both vCPUs busy at once can be slower than each alone (shared caches,
// memory, the host), so each round also steps the two pinned worlds at the same time, one on
// each vCPU (p0, p1: each one's step time while the other runs): the pair bound is
// min(t0, t1) (1 / p0 + 1 / p1), what two cores give two copies of the work over the faster
// one alone, with no barrier and nothing passed between them. The measured gain over the faster
// vCPU, divided by the pair bound, is how much of what the machine gave at that moment the split
// kept; the rest is ours (barriers, boundary rows, the serial part of a step).
//
// What a split of one step can keep on this machine is measured too: each round also steps the
// limit probe (float) on one thread and split into its two row blocks (a spin barrier a step),
// and "ours / probe" is our gain over the probe's gain in the same round: above 1, our split
// keeps more of the second core than the leanest split of the same cloth did at that moment.
struct InterleavedGain {
  struct Spread {
    double median = std::nan(""), p10 = std::nan(""), p90 = std::nan("");
  };
  Spread gain;         // one thread, unpinned, over two
  Spread gain_faster;  // one thread on the faster vCPU of the round, over two
  Spread bound;        // 1 + t_fast / t_slow of the round
  Spread pair_bound;   // t_fast (1 / p0 + 1 / p1) of the round
  Spread kept;         // gain_faster / pair_bound
  Spread batched;      // two threads: World::step_n's batches / one step() at a time
  Spread probe_gain;   // the limit probe (float): one thread over its split of one step
  Spread over_probe;   // gain / probe_gain of the round: our split against the lean one
  double us_cpu0 = std::nan(""), us_cpu1 = std::nan(""), us_two = std::nan("");  // medians
  double us_pair0 = std::nan(""), us_pair1 = std::nan("");
  int rounds = 0, block_steps = 0;
  // Rounds whose two-thread batches ended on one thread (ThreadChoice trying one thread for
  // kTrialSteps steps, or having chosen it, thread_choice.h), and the gain over the faster
  // vCPU in the rounds whose batches ended on the team.
  int one_thread_rounds = 0;
  Spread gain_faster_team;
};

// --rounds_out=FILE: every round's step times [us], as CSV (report.py plots them).
std::FILE* g_rounds = nullptr;

InterleavedGain::Spread spread(std::vector<double> v) {
  InterleavedGain::Spread s;
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  s.median = v[v.size() / 2];
  s.p10 = v[v.size() / 10];
  s.p90 = v[v.size() - 1 - v.size() / 10];
  return s;
}

InterleavedGain interleaved_gain(int n) {
  using Clock = std::chrono::steady_clock;
  mss::World& one = cloth_world(n);
  mss::World& two = cloth_world_2t(n);
  mss::World* on_cpu[2] = {&cloth_world_twin(n, 0), &cloth_world_twin(n, 1)};
  const auto time_steps = [](mss::World& w, int steps) {
    const Clock::time_point start = Clock::now();
    w.step_n(steps);
    return std::chrono::duration<double>(Clock::now() - start).count() / steps;
  };
  // One step() at a time: a phase of the team and the caller's checks for every step, as before
  // the batches of World::step_n (the same bits).
  const auto time_single_steps = [](mss::World& w, int steps) {
    const Clock::time_point start = Clock::now();
    for (int k = 0; k < steps; ++k) w.step();
    return std::chrono::duration<double>(Clock::now() - start).count() / steps;
  };
  // On a thread of its own, so that this thread (and the team it leads) stays where it was.
  const auto time_on = [&](int cpu, int steps) {
    double t = std::nan("");
    std::thread([&] {
      const PinnedTo pin(cpu);
      if (pin.ok()) t = time_steps(*on_cpu[cpu], steps);
    }).join();
    return t;
  };
  // Both pinned worlds at once, each on its own thread and vCPU, started together.
  const auto time_pair = [&](int steps, double* p) {
    std::atomic<int> ready{0};
    const auto body = [&](int cpu) {
      const PinnedTo pin(cpu);
      ready.fetch_add(1);
      while (ready.load() < 2) {
      }
      p[cpu] = pin.ok() ? time_steps(*on_cpu[cpu], steps) : std::nan("");
    };
    std::thread a(body, 0), b(body, 1);
    a.join();
    b.join();
  };
  // The limit probe's own split of one step (two row blocks, a spin barrier a step; its worker
  // is started before and stopped after its block, untimed, so it spins only while timed, and
  // runs on the other vCPU than its caller).
  Probe& lean = probe(ProbePrecision::kFloat, n);
  const auto time_probe = [&](int steps, bool split) {
    // The caller stays on its vCPU and the probe's worker starts on the other one.
    const PinnedTo stay(sched_getcpu());
    if (split) lean.step_two_threads();  // its worker started
    const Clock::time_point start = Clock::now();
    for (int k = 0; k < steps; ++k) split ? lean.step_two_threads() : lean.step();
    const double t = std::chrono::duration<double>(Clock::now() - start).count() / steps;
    lean.stop_two_threads();
    return t;
  };
  time_steps(two, 16);  // the team awake and its rows balanced
  InterleavedGain g;
  // At least 8 steps: on 512^2 (3-4 ms a step) blocks of 2 steps gave ratios from 0.8 to 1.8.
  g.block_steps = std::max(8, static_cast<int>(0.01 / time_steps(one, 16)));
  for (int cpu = 0; cpu < 2; ++cpu) time_on(cpu, 16);  // their caches warm on their vCPU
  g.rounds = 41;
  std::vector<double> gain, gain_faster, gain_faster_team, bound, pair_bound, kept, t0s, t1s,
      t2s, p0s, p1s, batched, probe_gain, over_probe;
  for (int r = 0; r < g.rounds; ++r) {
    const double t1 = time_steps(one, g.block_steps);
    // The block after the one-thread block finds the team asleep and its caches cold: batches
    // and single steps take turns at coming first (measured: the second block was up to a
    // third faster, whichever it was).
    double t2 = 0.0, t2_single = 0.0;
    bool on_team = false;
    if (r % 2 == 0) {
      t2 = time_steps(two, g.block_steps);
      on_team = two.threads_in_use() > 1;
      t2_single = time_single_steps(two, g.block_steps);
    } else {
      t2_single = time_single_steps(two, g.block_steps);
      t2 = time_steps(two, g.block_steps);
      on_team = two.threads_in_use() > 1;
    }
    if (!on_team) ++g.one_thread_rounds;
    batched.push_back(t2 / t2_single);
    const double c0 = time_on(0, g.block_steps);
    const double c1 = time_on(1, g.block_steps);
    double p[2];
    time_pair(g.block_steps, p);
    // The probe's split right after its one-thread block, as ours comes right after ours.
    const double q1 = time_probe(g.block_steps, false);
    const double q2 = time_probe(g.block_steps, true);
    gain.push_back(t1 / t2);
    probe_gain.push_back(q1 / q2);
    over_probe.push_back((t1 / t2) / (q1 / q2));
    if (g_rounds != nullptr) {
      std::fprintf(g_rounds, "%d,%d,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f,%d\n", n, r,
                   t1 * 1e6, t2 * 1e6, c0 * 1e6, c1 * 1e6, p[0] * 1e6, p[1] * 1e6,
                   t2_single * 1e6, q1 * 1e6, q2 * 1e6, on_team ? 1 : 0);
    }
    t2s.push_back(t2 * 1e6);
    if (std::isnan(c0) || std::isnan(c1) || std::isnan(p[0]) || std::isnan(p[1])) {
      continue;  // no pinning here: no per-vCPU figures
    }
    const double fast = std::min(c0, c1), slow = std::max(c0, c1);
    const double pair = fast * (1.0 / p[0] + 1.0 / p[1]);
    gain_faster.push_back(fast / t2);
    if (on_team) gain_faster_team.push_back(fast / t2);
    bound.push_back(1.0 + fast / slow);
    pair_bound.push_back(pair);
    kept.push_back(fast / t2 / pair);
    t0s.push_back(c0 * 1e6);
    t1s.push_back(c1 * 1e6);
    p0s.push_back(p[0] * 1e6);
    p1s.push_back(p[1] * 1e6);
  }
  g.gain = spread(gain);
  g.batched = spread(batched);
  g.probe_gain = spread(probe_gain);
  g.over_probe = spread(over_probe);
  g.gain_faster = spread(gain_faster);
  g.gain_faster_team = spread(gain_faster_team);
  g.bound = spread(bound);
  g.pair_bound = spread(pair_bound);
  g.kept = spread(kept);
  g.us_pair0 = spread(p0s).median;
  g.us_pair1 = spread(p1s).median;
  g.us_cpu0 = spread(t0s).median;
  g.us_cpu1 = spread(t1s).median;
  g.us_two = spread(t2s).median;
  return g;
}

// ---------------------------------------------------------------------------------------------
// Ratios from this run.

class RatioReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& r : runs) {
      auto it = r.counters.find("ns_per_spring_step");
      std::string name = r.benchmark_name();
      const std::string suffix = "/real_time";
      if (name.size() > suffix.size() &&
          name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0) {
        name.resize(name.size() - suffix.size());
      }
      if (it != r.counters.end() && !r.error_occurred) ns_[name] = it->second.value;
    }
    ConsoleReporter::ReportRuns(runs);
  }
  void print_ratios() const {
    std::printf(
        "\n== ratios from this run (ns per spring-step; >1 means the first is slower) ==\n");
    std::printf("%-10s %10s %10s %10s %10s %10s %12s %12s\n", "cloth", "ours", "probe_f32",
                "probe_f64", "ours/f32", "ours/f64", "f32 2t gain", "bullet_ex/ours");
    for (int n : kClothSizes) {
      const std::string s = "/cloth" + std::to_string(n);
      const double ours = get("ours_cd" + s), f32 = get("probe_f32" + s),
                   f64 = get("probe_f64" + s), f32t2 = get("probe_f32_2t" + s),
                   f32t1 = get("probe_f32_1t_wall" + s),
                   bex = get("bullet_deformable_explicit" + s);
      std::printf("%-10s %10.3f %10.3f %10.3f %10.2f %10.2f %12.2f %12.1f\n",
                  (std::to_string(n) + "^2").c_str(), ours, f32, f64, ours / f32, ours / f64,
                  f32t1 / f32t2, bex / ours);
    }
    for (int n : kClothSizes) {
      const std::string s = "/cloth" + std::to_string(n);
      std::printf("cloth %d^2: ours 2-thread gain (wall) %.2f; general path / fast path %.2f\n",
                  n, get("ours_cd_1t_wall" + s) / get("ours_cd_2t" + s),
                  get("ours_cd_general" + s) / get("ours_cd" + s));
      std::printf("cloth %d^2: two independent copies side by side do %.2fx (ours) and %.2fx "
                  "(probe f32) the work of one thread\n",
                  n, 2.0 * get("ours_cd_1t_wall" + s) / get("ours_cd_beside" + s),
                  2.0 * get("probe_f32_1t_wall" + s) / get("probe_f32_beside" + s));
    }
    for (int n : kClothSizes) {
      if (std::isnan(get("ours_cd_2t/cloth" + std::to_string(n)))) continue;  // filtered out
      const InterleavedGain g = interleaved_gain(n);
      std::printf("cloth %d^2: ours 2-thread gain, interleaved: median %.2f (p10 %.2f, p90 %.2f; "
                  "%d rounds of %d steps on 1 thread, then on 2)\n",
                  n, g.gain.median, g.gain.p10, g.gain.p90, g.rounds, g.block_steps);
      std::printf("cloth %d^2: limit probe f32 2-thread gain, interleaved: median %.2f (p10 %.2f, "
                  "p90 %.2f); ours / probe, the same rounds: median %.2f (p10 %.2f, p90 %.2f)\n",
                  n, g.probe_gain.median, g.probe_gain.p10, g.probe_gain.p90,
                  g.over_probe.median, g.over_probe.p10, g.over_probe.p90);
      std::printf("cloth %d^2: ours 2 threads, batches of steps (World::step_n) / one step() at "
                  "a time, interleaved: median %.3f (p10 %.3f, p90 %.3f)\n",
                  n, g.batched.median, g.batched.p10, g.batched.p90);
      std::printf("cloth %d^2: ours 2-thread gain over the faster vCPU, interleaved: median %.2f "
                  "(p10 %.2f, p90 %.2f); the vCPUs alone allow %.2f (p10 %.2f, p90 %.2f), "
                  "both busy %.2f (p10 %.2f, p90 %.2f); kept %.2f (p10 %.2f, p90 %.2f); "
                  "medians: 1 thread on cpu 0 %.1f us, on cpu 1 %.1f us, both busy %.1f / %.1f "
                  "us, 2 threads %.1f us\n",
                  n, g.gain_faster.median, g.gain_faster.p10, g.gain_faster.p90, g.bound.median,
                  g.bound.p10, g.bound.p90, g.pair_bound.median, g.pair_bound.p10,
                  g.pair_bound.p90, g.kept.median, g.kept.p10, g.kept.p90, g.us_cpu0, g.us_cpu1,
                  g.us_pair0, g.us_pair1, g.us_two);
      std::printf("cloth %d^2: %d of %d rounds' two-thread batches ended on one thread "
                  "(ThreadChoice trying or choosing one thread); over the faster vCPU in the "
                  "rounds on the team: median %.2f (p10 %.2f, p90 %.2f)\n",
                  n, g.one_thread_rounds, g.rounds, g.gain_faster_team.median,
                  g.gain_faster_team.p10, g.gain_faster_team.p90);
    }
    for (int n : kCubeThreadSizes) {
      const std::string s = "/cube" + std::to_string(n);
      std::printf("cube %d^3: ours 2-thread gain (wall) %.2f (1 thread %.2f ns, 2 threads %.2f ns "
                  "per spring-step)\n",
                  n, get("ours_cd_1t_wall" + s) / get("ours_cd_2t" + s), get("ours_cd_1t_wall" + s),
                  get("ours_cd_2t" + s));
    }
    for (int n : kBulletSizes) {
      const std::string s = "/cloth" + std::to_string(n);
      const double ours = get("ours_cd" + s);
      std::printf(
          "cloth %d^2: bullet/ours  deformable explicit %.1f, implicit %.1f, softbody %.1f\n", n,
          get("bullet_deformable_explicit" + s) / ours,
          get("bullet_deformable_implicit" + s) / ours, get("bullet_softbody" + s) / ours);
    }
  }

 private:
  double get(const std::string& name) const {
    auto it = ns_.find(name);
    return it == ns_.end() ? std::nan("") : it->second;
  }
  std::map<std::string, double> ns_;
};

void register_all() {
  for (int n : kClothSizes) {
    const std::string s = "/cloth" + std::to_string(n);
    benchmark::RegisterBenchmark(("ours_cd" + s).c_str(), [n](benchmark::State& st) {
      bm_world(st, &cloth_world(n));
    })->Unit(benchmark::kMicrosecond);
    benchmark::RegisterBenchmark(("ours_cd_general" + s).c_str(), [n](benchmark::State& st) {
      bm_world(st, &cloth_world_general(n));
    })->Unit(benchmark::kMicrosecond);
    benchmark::RegisterBenchmark(("ours_cd_2t" + s).c_str(), [n](benchmark::State& st) {
      bm_world(st, &cloth_world_2t(n));
    })->UseRealTime()->Unit(benchmark::kMicrosecond);
    benchmark::RegisterBenchmark(("ours_cd_1t_wall" + s).c_str(), [n](benchmark::State& st) {
      bm_world(st, &cloth_world(n));
    })->UseRealTime()->Unit(benchmark::kMicrosecond);
    benchmark::RegisterBenchmark(("ours_cd_beside" + s).c_str(), [n](benchmark::State& st) {
      bm_world_beside(st, n);
    })->UseRealTime()->Unit(benchmark::kMicrosecond);
    benchmark::RegisterBenchmark(("probe_f32" + s).c_str(), [n](benchmark::State& st) {
      bm_probe(st, ProbePrecision::kFloat, n, 1);
    })->Unit(benchmark::kMicrosecond);
    benchmark::RegisterBenchmark(("probe_f32_2t" + s).c_str(), [n](benchmark::State& st) {
      bm_probe(st, ProbePrecision::kFloat, n, 2);
    })->UseRealTime()->Unit(benchmark::kMicrosecond);
    benchmark::RegisterBenchmark(("probe_f32_1t_wall" + s).c_str(), [n](benchmark::State& st) {
      bm_probe(st, ProbePrecision::kFloat, n, 1);
    })->UseRealTime()->Unit(benchmark::kMicrosecond);
    benchmark::RegisterBenchmark(("probe_f32_beside" + s).c_str(), [n](benchmark::State& st) {
      bm_probe_beside(st, n);
    })->UseRealTime()->Unit(benchmark::kMicrosecond);
    benchmark::RegisterBenchmark(("probe_f64" + s).c_str(), [n](benchmark::State& st) {
      bm_probe(st, ProbePrecision::kDouble, n, 1);
    })->Unit(benchmark::kMicrosecond);
    benchmark::RegisterBenchmark(("probe_f64_2t" + s).c_str(), [n](benchmark::State& st) {
      bm_probe(st, ProbePrecision::kDouble, n, 2);
    })->UseRealTime()->Unit(benchmark::kMicrosecond);
    benchmark::RegisterBenchmark(("probe_f64_1t_wall" + s).c_str(), [n](benchmark::State& st) {
      bm_probe(st, ProbePrecision::kDouble, n, 1);
    })->UseRealTime()->Unit(benchmark::kMicrosecond);
  }
  for (int n : kCubeSizes) {
    benchmark::RegisterBenchmark(("ours_cd/cube" + std::to_string(n)).c_str(),
                                 [n](benchmark::State& st) { bm_world(st, &cube_world(n)); })
        ->Unit(benchmark::kMicrosecond);
    benchmark::RegisterBenchmark(
        ("ours_cd_general/cube" + std::to_string(n)).c_str(), [n](benchmark::State& st) {
          bm_world(st, &cube_world(n, mss::IntegratorType::kCentralDifference, false));
        })->Unit(benchmark::kMicrosecond);
  }
  for (int n : kCubeThreadSizes) {
    const std::string s = "/cube" + std::to_string(n);
    benchmark::RegisterBenchmark(("ours_cd_2t" + s).c_str(), [n](benchmark::State& st) {
      bm_world(st, &cube_world(n, mss::IntegratorType::kCentralDifference, true, 2));
    })->UseRealTime()->Unit(benchmark::kMicrosecond);
    benchmark::RegisterBenchmark(("ours_cd_1t_wall" + s).c_str(), [n](benchmark::State& st) {
      bm_world(st, &cube_world(n));
    })->UseRealTime()->Unit(benchmark::kMicrosecond);
  }
  for (mss::IntegratorType type : kLadder) {
    const std::string name = "ours_" + mss::integrator_name(type);
    for (int n : kLadderClothSizes) {
      benchmark::RegisterBenchmark((name + "/cloth" + std::to_string(n)).c_str(),
                                   [n, type](benchmark::State& st) {
                                     bm_world(st, &cloth_world(n, type));
                                   })
          ->Unit(benchmark::kMicrosecond);
    }
    for (int n : kCubeSizes) {
      benchmark::RegisterBenchmark((name + "/cube" + std::to_string(n)).c_str(),
                                   [n, type](benchmark::State& st) {
                                     bm_world(st, &cube_world(n, type));
                                   })
          ->Unit(benchmark::kMicrosecond);
    }
  }
  for (int sweeps : kVbdSweeps) {
    for (int factor : kVbdFactors) {
      const std::string name = "ours_vbd_" + std::to_string(sweeps) + "sw/cloth128_" +
                               std::to_string(factor) + "x";
      benchmark::RegisterBenchmark(name.c_str(), [sweeps, factor](benchmark::State& st) {
        bm_world(st, &vbd_world(sweeps, factor));
      })->Unit(benchmark::kMicrosecond);
    }
  }
  for (int factor : kVbdFactors) {
    const std::string name = "ours_vbd_plain_4sw/cloth128_" + std::to_string(factor) + "x";
    benchmark::RegisterBenchmark(name.c_str(), [factor](benchmark::State& st) {
      bm_world(st, &vbd_world(4, factor, false));
    })->Unit(benchmark::kMicrosecond);
  }
  for (int n : kBulletSizes) {
    for (BulletMode mode : {BulletMode::kDeformableExplicit, BulletMode::kDeformableImplicit,
                            BulletMode::kSoftBody}) {
      const std::string name = mss::bench::bullet_mode_name(mode) + "/cloth" + std::to_string(n);
      benchmark::RegisterBenchmark(name.c_str(), [n, mode](benchmark::State& st) {
        bm_bullet(st, n, mode);
      })->Unit(benchmark::kMicrosecond);
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  bool checks = true;
  std::vector<char*> args;
  for (int i = 0; i < argc; ++i) {
    const std::string arg = argv[i];
    const std::string rounds_out = "--rounds_out=";
    if (arg == "--no_checks") {
      checks = false;
    } else if (arg.compare(0, rounds_out.size(), rounds_out) == 0) {
      g_rounds = std::fopen(arg.c_str() + rounds_out.size(), "w");
      if (g_rounds == nullptr) {
        std::fprintf(stderr, "mss_bench_step: cannot write %s\n", arg.c_str() + rounds_out.size());
        return 1;
      }
      std::fprintf(g_rounds, "cloth,round,one_thread_us,two_threads_us,cpu0_us,cpu1_us,"
                             "pair_cpu0_us,pair_cpu1_us,two_threads_single_steps_us,"
                             "probe_one_thread_us,probe_two_threads_us,two_threads_on_team\n");
    } else {
      args.push_back(argv[i]);
    }
  }
  int n_args = static_cast<int>(args.size());
  benchmark::Initialize(&n_args, args.data());
  if (benchmark::ReportUnrecognizedArguments(n_args, args.data())) return 1;
  if (checks) run_checks();
  register_all();
  RatioReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  reporter.print_ratios();
  benchmark::Shutdown();
  if (g_rounds != nullptr) std::fclose(g_rounds);
  if (g_failed_checks > 0) {
    std::fprintf(stderr, "mss_bench_step: %d check(s) failed (NO / OFF / DOES NOT MOVE above)\n",
                 g_failed_checks);
    return 1;
  }
  return 0;
}
