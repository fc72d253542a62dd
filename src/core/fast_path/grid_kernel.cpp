#include "fast_path/grid_kernel.h"

#include <algorithm>
#include <type_traits>

#include "fast_path/kernels.h"

#include "mass_spring_sim/core/forces.h"
#include "mass_spring_sim/core/integrator.h"
#include "fast_path/spring_row.h"
#include "fast_path/thread_team.h"

namespace mass_spring_sim {

using namespace detail;  // NOLINT: the spring rows (spring_row.h)

GridKernel::GridKernel() = default;
GridKernel::~GridKernel() = default;

void GridKernel::clear() {
  bodies_.clear();
  buffers_.clear();
  sweeper_.clear();
}

bool GridKernel::build(const Model& model, const Springs& active) {
  clear();
  // Every body with nodes must be a cloth on the builder's grid (node (r, c) = r cols + c):
  // the sweep updates grid nodes only.
  std::vector<int> grid_of_body(model.bodies.size(), -1);
  for (std::size_t b = 0; b < model.bodies.size(); ++b) {
    const Body& body = model.bodies[b];
    if (body.node_count == 0) continue;
    const int rows = body.grid[0], cols = body.grid[1];
    if (body.type != BodyType::kCloth || rows < 2 || cols < 2 || body.grid[2] != 0 ||
        rows * cols != body.node_count) {
      clear();
      return false;
    }
    GridBody g;
    g.first_node = body.first_node;
    g.rows = rows;
    g.cols = cols;
    g.uniform_mass = uniform_inverse_mass(model, body, &g.inv_mass_all);
    grid_of_body[b] = static_cast<int>(bodies_.size());
    bodies_.push_back(std::move(g));
  }
  if (bodies_.empty()) return false;
  const std::vector<int> body_of_node = owner_of_nodes(model, grid_of_body);
  // Spring s: its grid body, family and slot; false if it is no grid spring.
  const auto place = [&](int s, SpringPlace& out) {
    const int gb = body_of_node[active.i[s]];
    if (gb < 0 || body_of_node[active.j[s]] != gb) return false;
    const GridBody& g = bodies_[gb];
    int a = active.i[s] - g.first_node, b = active.j[s] - g.first_node;
    if (a > b) std::swap(a, b);  // the force of a spring does not depend on its orientation
    const int ra = a / g.cols, ca = a % g.cols, rb = b / g.cols, cb = b % g.cols;
    out.body = gb;
    if (rb == ra && cb == ca + 1) {
      out.family = kH;
      out.slot = a;
    } else if (rb == ra + 1 && cb == ca) {
      out.family = kV;
      out.slot = a;
    } else if (rb == ra + 1 && cb == ca + 1) {
      out.family = kD;
      out.slot = a;
    } else if (rb == ra + 1 && cb == ca - 1) {
      out.family = kA;  // stored at the cell's corner (ra, ca - 1)
      out.slot = a - 1;
    } else {
      return false;
    }
    return true;
  };
  // Only the arrays each family needs (a uniform family keeps k_all and d_all: 32 of the 168
  // bytes a step moved per node then; rest lengths as offsets: 16 more), then its springs.
  const auto slots = [](const GridBody& g) { return static_cast<std::size_t>(g.rows) * g.cols; };
  if (!place_springs<kFamilies>(active, bodies_, place, slots)) {
    clear();
    return false;
  }
  return true;
}

void GridKernel::make_blocks(int threads) {
  std::vector<int> rows(bodies_.size());
  for (std::size_t b = 0; b < bodies_.size(); ++b) rows[b] = bodies_[b].rows;
  sweeper_.make_blocks(threads, rows);
  const std::vector<Block>& blocks = sweeper_.blocks();
  buffers_.resize(blocks.size());
  for (std::size_t i = 0; i < blocks.size(); ++i) {
    size_row_buffers(bodies_[blocks[i].body].cols, buffers_[i]);
  }
  for (GridBody& g : bodies_) {
    g.wave_levels = g.rows * g.cols >= kWaveNodes ? kWaveLevels : 1;
  }
  size_wave_buffers();
}

void GridKernel::set_wave_levels(int levels) {
  for (GridBody& g : bodies_) g.wave_levels = std::max(1, std::min(levels, kMaxWaveLevels));
  size_wave_buffers();
}

void GridKernel::size_wave_buffers() {
  int total = 0;
  bool waves = false;
  for (GridBody& g : bodies_) {
    g.wave_first = total;
    total += g.wave_levels;
    waves = waves || g.wave_levels > 1;
  }
  wave_buffers_.clear();
  if (!waves) return;
  wave_buffers_.resize(static_cast<std::size_t>(total));
  for (const GridBody& g : bodies_) {
    for (int level = 0; level < g.wave_levels; ++level) {
      size_row_buffers(g.cols, wave_buffers_[g.wave_first + level]);
    }
  }
}

void GridKernel::size_row_buffers(int cols, RowBuffers& buf) {
  // The buffers one after the other in one zeroed arena, each at an odd number of line pairs
  // from the next (RowBuffers in grid_kernel.h): consecutive ones then start at distinct
  // addresses modulo 4 kB, up to 32 of them.
  const auto stride = [](std::size_t values, std::size_t size) {
    std::size_t pairs = (values * size + kLinePair - 1) / kLinePair;
    if (pairs % 2 == 0) ++pairs;
    return pairs * kLinePair;
  };
  const std::size_t xs = stride(padded(cols), sizeof(double));
  const std::size_t fs = stride(padded(cols), sizeof(float));
  // accel: 8 values more, to start each row at the state's offset within a line (sweep_rows).
  const std::size_t as = stride(3 * cols + kLineDoubles, sizeof(double));
  const std::size_t bytes = 9 * xs + (9 + 12 + 9) * fs + as;
  buf.arena.assign(bytes / sizeof(double), 0.0);
  char* next = reinterpret_cast<char*>(buf.arena.data());
  const auto carve = [&next](auto& span, std::size_t values, std::size_t step) {
    using T = std::remove_reference_t<decltype(*span.p)>;
    span.p = reinterpret_cast<T*>(next);
    span.n = static_cast<int>(values);
    next += step;
  };
  for (auto& slot : buf.x)
    for (auto& c : slot) carve(c, padded(cols), xs);
  for (auto& slot : buf.w)
    for (auto& c : slot) carve(c, padded(cols), fs);
  // Entry c + 1 holds column c. Entry 0 stays zero; entry cols of H, D and A (whose last
  // column has no spring) is the zero force of an empty slot; entries past cols are the
  // padding of whole vectors (kLanes), never read.
  for (auto& f : buf.cur)
    for (auto& c : f) carve(c, padded(cols), fs);
  for (auto& f : buf.prev)
    for (auto& c : f) carve(c, padded(cols), fs);
  carve(buf.accel, 3 * cols, as);
}

void GridKernel::run_on_team(void (*fn)(void*, int), void* context) {
  sweeper_.run_on_team(fn, context);
}

int GridKernel::node_thread(int node) const {
  if (sweeper_.last_step_threads() <= 1) return 0;
  for (const Block& b : sweeper_.blocks()) {
    const GridBody& g = bodies_[b.body];
    if (node >= g.first_node + b.begin * g.cols && node < g.first_node + b.end * g.cols) {
      return b.thread;
    }
  }
  return 0;
}

std::size_t GridKernel::bytes() const {
  std::size_t n = 0;
  for (const GridBody& g : bodies_) {
    for (const Params& p : g.family) n += p.bytes();
  }
  for (const RowBuffers& buf : buffers_) n += buf.arena.size() * sizeof(double);
  for (const RowBuffers& buf : wave_buffers_) n += buf.arena.size() * sizeof(double);
  return n;
}

void GridKernel::load_row(const KernelTable& kernels, const GridBody& g, int r, const double* x,
                          const double* xp, bool damping, RowBuffers& buf, int slot) const {
  const int C = g.cols;
  load_nodes(kernels, C, x + 3 * (g.first_node + r * C), xp + 3 * (g.first_node + r * C), damping,
             buf, slot);
}

void GridKernel::lower_springs(const GridBody& g, int r, const StepConstants& k,
                               const RowBuffers& buf, int slot_r, int slot_next,
                               RowSpan<float> (*out)[3]) const {
  const int C = g.cols;
  if (r + 1 >= g.rows) {
    for (int f = 0; f < 3; ++f)
      for (auto& c : out[f]) std::fill(c.begin(), c.end(), 0.0f);
    return;
  }
  const int rs = r * C;
  // V (r, c)-(r+1, c); D (r, c)-(r+1, c+1); A (r, c+1)-(r+1, c), stored at (r, c).
  const KernelTable& t = *k.kernels;
  family_row(t, k.damping, C, buf, slot_r, 0, slot_next, 0, g.family[kV], rs, k.inv_dt, out[0], 1);
  family_row(t, k.damping, C - 1, buf, slot_r, 0, slot_next, 1, g.family[kD], rs, k.inv_dt, out[1],
             1);
  family_row(t, k.damping, C - 1, buf, slot_r, 1, slot_next, 0, g.family[kA], rs, k.inv_dt, out[2],
             1);
}

void GridKernel::prepare_block(const Block& b, const StepConstants& k, RowBuffers& buf,
                               const double* x, const double* xp) const {
  // What this block reads of rows that other blocks update: its first row, the row above it
  // (for the springs across the upper boundary) and the row below its last one.
  const GridBody& g = bodies_[b.body];
  load_row(*k.kernels, g, b.begin, x, xp, k.damping, buf, 0);
  if (b.begin > 0) {
    load_row(*k.kernels, g, b.begin - 1, x, xp, k.damping, buf, 1);
    lower_springs(g, b.begin - 1, k, buf, 1, 0, buf.prev);
  } else {
    for (auto& f : buf.prev)
      for (auto& c : f) std::fill(c.begin(), c.end(), 0.0f);
  }
  const int tail = tail_slot(b, g);
  if (tail >= 0) load_row(*k.kernels, g, b.end, x, xp, k.damping, buf, tail);
}

bool GridKernel::sweep_block(const Model& model, const StepConstants& k, const Block& b,
                             RowBuffers& buf, double* x, double* xp, double* v,
                             const Neighbours& wait) const {
  int cur = 0;  // prepare_block put row begin there
  return sweep_rows(model, k, b, buf, x, xp, v, wait, b.begin, b.end, cur);
}

bool GridKernel::sweep_rows(const Model& model, const StepConstants& k, const Block& b,
                            RowBuffers& buf, double* x, double* xp, double* v,
                            const Neighbours& wait, int row_begin, int row_end,
                            int& cur) const {
  // One call of the level's kernels for the rows (kernels.cpp, grid_sweep): row r + 1 into the
  // free slot (slots 0 and 1 alternate; slot 2 holds the tail row, read by prepare_block because
  // the next block updates it); H of row r, then V, D, A down to row r + 1; the gather and
  // Eq. 11 for the nodes of row r (entry c + 1 of a padded buffer is column c): node (r, c) is
  // end j of H(r, c-1), V(r-1, c), D(r-1, c-1), A(r-1, c) (sign +) and end i of H(r, c),
  // V(r, c), D(r, c), A(r, c-1) (sign -);
  //   u_{t+dt} = [dt^2 (g + f / m) + 2 u_t - (1 - c dt/2) u_{t-dt}] / (1 + c dt/2)
  //   v_{t+dt} = (3 u_{t+dt} - 4 u_t + u_{t-dt}) / (2 dt),
  // dt^2 a stored node by node (x, y, z) as the state is, then Eq. 11 over the row's 3 C
  // degrees of freedom as one flat loop. Row r is about to be overwritten: the neighbour that
  // reads it (the block above reads the first row, the block below the last) must have read it.
  // A body of one node mass (the builder's) reads no 1/m per node.
  const GridBody& g = bodies_[b.body];
  GridSweepArgs a;
  a.buf = &buf;
  for (int f = 0; f < kFamilies; ++f) a.family[f] = g.family[f].none ? nullptr : &g.family[f].view;
  a.rows = g.rows;
  a.cols = g.cols;
  a.row_begin = row_begin;
  a.row_end = row_end;
  a.block_begin = b.begin;
  a.block_end = b.end;
  a.tail_slot = tail_slot(b, g);
  a.x = x + 3 * g.first_node;
  a.x_prev = xp + 3 * g.first_node;
  a.v = v != nullptr ? v + 3 * g.first_node : nullptr;
  a.inv_mass = g.uniform_mass ? nullptr : model.inv_mass.data() + g.first_node;
  a.inv_mass_all = g.inv_mass_all;
  a.dt2 = k.dt2;
  a.prev_factor = k.prev_factor;
  a.inv_denominator = k.inv_denominator;
  a.half_inv_dt = k.half_inv_dt;
  for (int comp = 0; comp < 3; ++comp) a.g[comp] = k.g[comp];
  a.inv_dt = k.inv_dt;
  a.damping = k.damping;
  if (wait.upper != nullptr || wait.lower != nullptr) {
    a.wait = [](void* context, int which) {
      const Neighbours& n = *static_cast<const Neighbours*>(context);
      wait_for(which == 0 ? n.upper : n.lower, n.step);
    };
    a.wait_context = const_cast<Neighbours*>(&wait);
  }
  return k.kernels->grid_sweep(a, &cur) != 0;
}

int GridKernel::run_waves(const Model& model, const StepConstants& k, double* x, double* xp,
                          double* v, int n, const Prescribe& prescribe) {
  // Each body on its own (no spring joins two): its wave_levels steps at a time, step s0 + L
  // sweeping row pos - L at position pos, in the order L = 0, 1, ... Row r of step s0 + L reads
  // row r + 1 as step s0 + L - 1 left it (updated just before, at the same position) and
  // overwrites row r, which step s0 + L - 1 no longer needs (it keeps what it read of a row in
  // its own row buffers). Every row of every step is computed from the same inputs by the same
  // code as in single steps: the same bits.
  int finite_steps = n;
  for (int gb = 0; gb < static_cast<int>(bodies_.size()); ++gb) {
    const GridBody& g = bodies_[gb];
    Block whole;
    whole.body = gb;
    whole.begin = 0;
    whole.end = g.rows;
    int cur[kMaxWaveLevels] = {};
    for (int s0 = 0; s0 < n; s0 += g.wave_levels) {
      const int levels = std::min(g.wave_levels, n - s0);
      for (int pos = 0; pos < g.rows + levels - 1; ++pos) {
        for (int level = 0; level < levels; ++level) {
          const int r = pos - level;
          if (r < 0 || r >= g.rows) continue;
          RowBuffers& buf = wave_buffers_[g.wave_first + level];
          if (r == 0) {
            prepare_block(whole, k, buf, x, xp);
            cur[level] = 0;
          }
          const int step = s0 + level;
          const bool finite = sweep_rows(model, k, whole, buf, x, xp, step + 1 == n ? v : nullptr,
                                         {}, r, r + 1, cur[level]);
          if (!finite) finite_steps = std::min(finite_steps, step);
          if (prescribe.fn) {
            prescribe.fn(prescribe.context, g.first_node + r * g.cols,
                         g.first_node + (r + 1) * g.cols);
          }
        }
      }
    }
  }
  return finite_steps;
}

bool GridKernel::step(const Model& model, const StepParams& params, Matrix3Xd& x,
                      Matrix3Xd& x_prev, Matrix3Xd& v) {
  return step_n(model, params, x, x_prev, v, 1, Prescribe()) == 1;
}

int GridKernel::step_n(const Model& model, const StepParams& params, Matrix3Xd& x,
                       Matrix3Xd& x_prev, Matrix3Xd& v, int steps,
                       const Prescribe& prescribe) {
  return step_n(model, params, x.data(), x_prev.data(), v.data(), steps, prescribe);
}

int GridKernel::step_n(const Model& model, const StepParams& params, double* px, double* pp,
                       double* pv, int steps, const Prescribe& prescribe) {
  const int threads = std::max(1, std::min(params.threads, kMaxThreads));
  // World prepares on a thread change.
  if (threads != sweeper_.blocks_threads()) make_blocks(threads);
  const StepConstants k(params);
  const std::vector<Block>& blocks = sweeper_.blocks();
  // Block b reads row begin, the row above it and the springs across the upper boundary, and
  // the row below its last (prepare_block); it overwrites its first row once the block above
  // has read it, its last once the block below has.
  auto prepare = [&](int b) { prepare_block(blocks[b], k, buffers_[b], px, pp); };
  auto sweep = [&](int b, bool last, const BlockFlags* upper, const BlockFlags* lower,
                   std::uint64_t step) {
    Neighbours wait;
    wait.step = step;
    if (upper != nullptr) wait.upper = &upper->prepared;
    if (lower != nullptr) wait.lower = &lower->prepared;
    return sweep_block(model, k, blocks[b], buffers_[b], px, pp, last ? pv : nullptr, wait);
  };
  auto prescribe_block = [&](int b) {
    if (!prescribe.fn) return;
    const GridBody& g = bodies_[blocks[b].body];
    prescribe.fn(prescribe.context, g.first_node + blocks[b].begin * g.cols,
                 g.first_node + blocks[b].end * g.cols);
  };
  auto prescribe_all = [&] {
    if (prescribe.fn) prescribe.fn(prescribe.context, 0, model.node_count());
  };
  // `n` steps on the team or on this thread; one thread sweeps a large body in waves.
  const auto run = [&](bool team, int n) {
    if (!team && n > 1 && !wave_buffers_.empty()) {
      return run_waves(model, k, px, pp, pv, n, prescribe);
    }
    return sweeper_.run_batch(team, n, prepare, sweep, prescribe_block, prescribe_all);
  };
  // With a team, ThreadChoice times every batch and picks the team or this thread alone; a
  // batch never spans two of its choices.
  return sweeper_.step_n(steps, threads, run);
}

}  // namespace mass_spring_sim
