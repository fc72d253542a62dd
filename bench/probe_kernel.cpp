// The limit probe's kernel (see probe_kernel.h). This file alone is compiled with -O3 and, by
// scripts/bench.sh, -march=native (cmake/bench.cmake): it holds no Eigen type, so nothing whose
// layout depends on those flags crosses into the other files.
#include "probe_kernel.h"

#include "fast_path/line_vector.h"

#include <sched.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <thread>
#include <vector>

namespace mass_spring_sim {
namespace bench {
namespace {

// Spring rows run in whole vectors of kLanes (AVX-512: 16 floats), as the core's do
// (spring_row.h): the springs past a row's end read padding and write entries the gather never
// reads, instead of leaving a scalar remainder loop.
constexpr int kLanes = 16;
int whole_lanes(int n) { return (n + kLanes - 1) / kLanes * kLanes; }

template <typename T>
class GridProbe final : public Probe {
 public:
  // One stiffness and damping for every spring (the cloth's, as the core keeps them for the
  // builder's uniform families) and a rest length per slot, zero where there is no spring.
  struct Family {
    T k = T(0), d = T(0);  // N/m, N*s/m
    std::vector<T> l0;     // m; shape rows*cols, then padding (zero)
  };

  // Builds the same cloth as bench::cloth_yaml (node masses equal, rest length = initial
  // distance, corners (0,0) and (0,cols-1) pinned). `u0` and `u_prev` are 3 x N, column-major
  // (x0 y0 z0 x1 ...), as in our State, so the probe can start from exactly the World's state.
  GridProbe(int rows, int cols, double node_mass_kg, double k_n_per_m, double d_n_s_per_m,
            double gravity_z, double dt_s, const double* u0, const double* u_prev)
      : rows_(rows), cols_(cols), n_(rows * cols) {
    // Whole-vector spring rows read up to kLanes + cols + 1 entries past a row's first node.
    const int padded = n_ + cols + 1 + kLanes;
    for (int b = 0; b < 3; ++b) {
      for (int c = 0; c < 3; ++c) buf_[b][c].assign(padded, T(0));
    }
    for (int c = 0; c < 3; ++c) x0_[c].assign(padded, T(0));
    for (int i = 0; i < n_; ++i) {
      for (int c = 0; c < 3; ++c) {
        x0_[c][i] = static_cast<T>(u0[3 * i + c]);
        buf_[1][c][i] = T(0);
        buf_[0][c][i] = static_cast<T>(u_prev[3 * i + c] - u0[3 * i + c]);
      }
    }
    // One node mass; the pinned nodes are put back after each step (finish_step).
    inv_m_ = static_cast<T>(1.0 / node_mass_kg);
    pinned_ = {0, cols - 1};
    // Rest length from the stored reference positions, in T, so the rest state is force-free.
    auto rest = [&](int a, int b) {
      const T dx = x0_[0][a] - x0_[0][b], dy = x0_[1][a] - x0_[1][b], dz = x0_[2][a] - x0_[2][b];
      return std::sqrt(dx * dx + dy * dy + dz * dz);
    };
    for (Family* f : {&h_, &v_, &dg_, &ad_}) {
      f->k = static_cast<T>(k_n_per_m);
      f->d = static_cast<T>(d_n_s_per_m);
      f->l0.assign(padded, T(0));
    }
    for (int r = 0; r < rows; ++r) {
      for (int c = 0; c < cols; ++c) {
        const int i = r * cols + c;
        auto set = [&](Family& f, int a, int b) { f.l0[i] = rest(a, b); };
        if (c + 1 < cols) set(h_, i, i + 1);
        if (r + 1 < rows) set(v_, i, i + cols);
        if (r + 1 < rows && c + 1 < cols) set(dg_, i, i + cols + 1);
        if (r + 1 < rows && c + 1 < cols) set(ad_, i + 1, i + cols);
      }
    }
    g_z_ = static_cast<T>(gravity_z);
    dt2_ = static_cast<T>(dt_s * dt_s);
    inv_dt_ = static_cast<T>(1.0 / dt_s);
    for (auto& s : scratch_) s.resize(cols);
  }

  ~GridProbe() override { stop_two_threads(); }
  GridProbe(const GridProbe&) = delete;
  GridProbe& operator=(const GridProbe&) = delete;

  long spring_count() const override {
    return 2L * rows_ * cols_ - rows_ - cols_ + 2L * (rows_ - 1) * (cols_ - 1);
  }

  // One step on the calling thread.
  void step() override {
    sweep(0, rows_, scratch_[0]);
    finish_step();
  }

  // One step split into two row blocks: this thread and one persistent worker, a spin barrier
  // at the end. Results are bitwise identical to step(): every node's force is summed in the
  // same order whichever thread computes it.
  void step_two_threads() override {
    if (!worker_.joinable()) start_worker();
    const int mid = rows_ / 2;
    go_.fetch_add(1, std::memory_order_release);
    sweep(0, mid, scratch_[0]);
    const unsigned target = go_.load(std::memory_order_relaxed);
    for (int spins = 0; done_.load(std::memory_order_acquire) != target; ++spins) {
      if (spins > 1000) std::this_thread::yield();  // the other thread lost its core
    }
    finish_step();
  }

  // Position of node i at the current time (u_t), component c.
  double position(int i, int c) const override {
    return static_cast<double>(x0_[c][i]) + static_cast<double>(buf_[cur_][c][i]);
  }
  int node_count() const override { return n_; }

 private:
  // One per thread. Each thread swaps the headers of its buffers at every row and writes the
  // buffers themselves: the struct and every buffer own whole line pairs (line_vector.h), so the
  // two threads never write the same cache line (they did until the limit probe's two threads
  // were compared with the independent pair of docs/benchmarks.md).
  struct alignas(kLinePair) RowScratch {
    // Row buffers of spring force (x, y, z) for families H, V, D, A of the current row and
    // V, D, A of the row above, padded by one zero at each end for the diagonal families.
    // Whole vectors past the row's end (kLanes).
    LineVector<T> cur[4][3], prev[3][3];
    void resize(int cols) {
      for (auto& f : cur)
        for (auto& c : f) c.assign(whole_lanes(cols) + 1, T(0));
      for (auto& f : prev)
        for (auto& c : f) c.assign(whole_lanes(cols) + 1, T(0));
    }
  };

  // F for the n springs s = 0..n-1 of one family whose ends are nodes row_start + s + ia and
  // row_start + s + ib; rest lengths at row_start + s. Written to out (x, y, z) at [s]; runs
  // n rounded up to whole vectors.
  void spring_row(int n, int ia, int ib, const Family& fam, int row_start, T* __restrict ox,
                  T* __restrict oy, T* __restrict oz) const {
    const T* __restrict x0 = x0_[0].data() + row_start;
    const T* __restrict y0 = x0_[1].data() + row_start;
    const T* __restrict z0 = x0_[2].data() + row_start;
    const T* __restrict x = buf_[cur_][0].data() + row_start;
    const T* __restrict y = buf_[cur_][1].data() + row_start;
    const T* __restrict z = buf_[cur_][2].data() + row_start;
    const T* __restrict px = buf_[prv_][0].data() + row_start;
    const T* __restrict py = buf_[prv_][1].data() + row_start;
    const T* __restrict pz = buf_[prv_][2].data() + row_start;
    const T* __restrict l0 = fam.l0.data() + row_start;
    const T k = fam.k, d_inv_dt = fam.d * inv_dt_;
    const int lanes = whole_lanes(n);
#pragma GCC ivdep
    for (int s = 0; s < lanes; ++s) {
      const int a = s + ia, b = s + ib;
      // r = x_a - x_b = (x0_a - x0_b) + (u_a - u_b): the small displacements keep their bits.
      const T rx = (x0[a] - x0[b]) + (x[a] - x[b]);
      const T ry = (y0[a] - y0[b]) + (y[a] - y[b]);
      const T rz = (z0[a] - z0[b]) + (z[a] - z[b]);
      const T l = std::sqrt(rx * rx + ry * ry + rz * rz);
      // No spring in the slot (l0 = 0), or no direction: no force.
      const T inv_l = l > T(1e-12) && l0[s] > T(0) ? T(1) / l : T(0);
      const T vx = (x[a] - px[a]) - (x[b] - px[b]);
      const T vy = (y[a] - py[a]) - (y[b] - py[b]);
      const T vz = (z[a] - pz[a]) - (z[b] - pz[b]);
      const T m = k * (l - l0[s]) + d_inv_dt * (vx * rx + vy * ry + vz * rz) * inv_l;
      const T w = m * inv_l;
      ox[s] = w * rx;
      oy[s] = w * ry;
      oz[s] = w * rz;
    }
  }

  // Spring rows V, D, A below row r into dst[3][3] (padded layout), zero for the last row.
  void lower_rows(int r, LineVector<T> (*dst)[3]) const {
    const int C = cols_;
    const int rs = r * C;
    if (r + 1 >= rows_) {
      for (int f = 0; f < 3; ++f)
        for (int c = 0; c < 3; ++c) std::fill(dst[f][c].begin(), dst[f][c].end(), T(0));
      return;
    }
    // V: n = C, a = c, b = c + C; stored unpadded at [c].
    spring_row(C, 0, C, v_, rs, dst[0][0].data(), dst[0][1].data(), dst[0][2].data());
    // D: n = C-1, a = c, b = c + C + 1; padded: [c+1].
    spring_row(C - 1, 0, C + 1, dg_, rs, dst[1][0].data() + 1, dst[1][1].data() + 1,
               dst[1][2].data() + 1);
    // A: n = C-1, a = c + 1, b = c + C (parameters stored at c); padded: [c+1].
    spring_row(C - 1, 1, C, ad_, rs, dst[2][0].data() + 1, dst[2][1].data() + 1,
               dst[2][2].data() + 1);
  }

  // Rows [r0, r1): spring rows, gather, Eq. 11 with c = 0: u_{t+dt} = dt^2 a + 2 u_t - u_{t-dt}.
  void sweep(int r0, int r1, RowScratch& s) {
    const int C = cols_;
    if (r0 > 0) {
      lower_rows(r0 - 1, s.prev);
    } else {
      for (auto& f : s.prev)
        for (auto& c : f) std::fill(c.begin(), c.end(), T(0));
    }
    for (int r = r0; r < r1; ++r) {
      const int rs = r * C;
      // H: n = C-1, a = c, b = c+1; padded [c+1], [0] and [C] stay zero.
      spring_row(C - 1, 0, 1, h_, rs, s.cur[0][0].data() + 1, s.cur[0][1].data() + 1,
                 s.cur[0][2].data() + 1);
      lower_rows(r, &s.cur[1]);
      for (int comp = 0; comp < 3; ++comp) {
        const T* __restrict H = s.cur[0][comp].data();
        const T* __restrict V = s.cur[1][comp].data();
        const T* __restrict D = s.cur[2][comp].data();
        const T* __restrict A = s.cur[3][comp].data();
        const T* __restrict Vp = s.prev[0][comp].data();
        const T* __restrict Dp = s.prev[1][comp].data();
        const T* __restrict Ap = s.prev[2][comp].data();
        const T* __restrict u = buf_[cur_][comp].data() + rs;
        const T* __restrict up = buf_[prv_][comp].data() + rs;
        T* __restrict un = buf_[nxt_][comp].data() + rs;
        const T im = inv_m_;
        const T g = comp == 2 ? g_z_ : T(0);
        const T dt2 = dt2_;
        for (int c = 0; c < C; ++c) {
          // Node (r, c) is end j of H[c-1], V(r-1)[c], D(r-1)[c-1], A(r-1)[c] (sign +) and end
          // i of H[c], V[c], D[c], A[c-1] (sign -); padded indices shift D, A, H by one.
          const T f = (H[c] - H[c + 1]) + (Vp[c] - V[c]) + (Dp[c] - D[c + 1]) + (Ap[c + 1] - A[c]);
          un[c] = dt2 * (g + f * im) + T(2) * u[c] - up[c];
        }
      }
      for (int f = 0; f < 3; ++f) std::swap(s.prev[f], s.cur[f + 1]);
    }
  }

  void finish_step() {
    for (int p : pinned_) {
      for (int c = 0; c < 3; ++c) buf_[nxt_][c][p] = buf_[cur_][c][p];
    }
    const int old_prev = prv_;
    prv_ = cur_;
    cur_ = nxt_;
    nxt_ = old_prev;
  }

  void start_worker() {
    stop_.store(false, std::memory_order_relaxed);
    // A restarted worker must not take the phases of its predecessor for new ones.
    const unsigned start = go_.load(std::memory_order_relaxed);
    const int caller_cpu = sched_getcpu();
    worker_ = std::thread([this, start, caller_cpu] {
      // Off the caller's vCPU: a new thread often starts on its creator's, and two spinning
      // threads on one vCPU take turns (the split measured 0.77x one thread on 64^2 that way).
      // Its inherited mask may be the caller's pinned vCPU alone: every online vCPU but that.
      const long online = sysconf(_SC_NPROCESSORS_ONLN);
      cpu_set_t cpus;
      CPU_ZERO(&cpus);
      for (int c = 0; c < online && c < CPU_SETSIZE; ++c) {
        if (c != caller_cpu) CPU_SET(c, &cpus);
      }
      if (caller_cpu >= 0 && CPU_COUNT(&cpus) > 0) sched_setaffinity(0, sizeof cpus, &cpus);
      unsigned seen = start;
      for (;;) {
        unsigned g;
        for (int spins = 0; (g = go_.load(std::memory_order_acquire)) == seen; ++spins) {
          if (spins > 1000) std::this_thread::yield();
        }
        if (stop_.load(std::memory_order_acquire)) return;
        seen = g;
        sweep(rows_ / 2, rows_, scratch_[1]);
        done_.store(g, std::memory_order_release);
      }
    });
  }
  void stop_two_threads() override {
    if (!worker_.joinable()) return;
    stop_.store(true, std::memory_order_release);
    go_.fetch_add(1, std::memory_order_release);
    worker_.join();
  }

  int rows_, cols_, n_;
  // Positions are stored as x0 + u: the reference x0 (initial positions) and the displacement u
  // in three rotating buffers (u_{t-dt}, u_t, u_{t+dt}). In float, absolute positions near 1 m
  // have an ulp of 6e-8 m, larger than the step's increment dt^2 g (2.5e-8 m at dt = 5e-5 s):
  // the cloth would not move. Displacements start at zero and keep the increment's bits.
  std::vector<T> x0_[3];      // [component], shape N, then padding (zero)
  std::vector<T> buf_[3][3];  // [buffer][component], shape N each, then padding (zero)
  int prv_ = 0, cur_ = 1, nxt_ = 2;
  T inv_m_;
  std::vector<int> pinned_;
  Family h_, v_, dg_, ad_;
  T g_z_, dt2_, inv_dt_;
  RowScratch scratch_[2];
  std::thread worker_;
  // Written by the calling thread and by the worker: a line pair each.
  alignas(kLinePair) std::atomic<unsigned> go_{0};
  alignas(kLinePair) std::atomic<unsigned> done_{0};
  std::atomic<bool> stop_{false};
};

}  // namespace

std::unique_ptr<Probe> make_grid_probe(ProbePrecision precision, int rows, int cols,
                                       double node_mass_kg, double k_n_per_m,
                                       double d_n_s_per_m, double gravity_z, double dt_s,
                                       const double* u0, const double* u_prev) {
  if (precision == ProbePrecision::kFloat) {
    return std::unique_ptr<Probe>(new GridProbe<float>(rows, cols, node_mass_kg, k_n_per_m,
                                                       d_n_s_per_m, gravity_z, dt_s, u0, u_prev));
  }
  return std::unique_ptr<Probe>(new GridProbe<double>(rows, cols, node_mass_kg, k_n_per_m,
                                                      d_n_s_per_m, gravity_z, dt_s, u0, u_prev));
}

}  // namespace bench
}  // namespace mass_spring_sim
