// The fast path of the central-difference step (Eqs. 1-2 and 11) for cloth bodies whose springs
// all lie on the builder's regular grid: edges along rows (H) and columns (V) and the two cell
// diagonals (D, A). Chosen automatically when the integrator is prepared (CentralDifference::
// prepare) if every active spring is such a spring; anything else (bend springs, ropes, cubes,
// custom springs, springs between bodies) takes the general gather path of central_difference.cpp.
//
// What makes it fast (the layout of the limit probe, bench/probe_kernel.h):
// - No index arrays: the grid gives both ends of every spring by offset. Per-spring k, d and l0
//   are stored per family at the index of the spring's first node, shape rows x cols (slots of
//   missing springs, e.g. cut or torn ones, hold k = d = 0 and give no force). A family whose
//   springs share one k and one d (the builder's cloths) keeps just those two values, and its
//   missing springs are the slots with (almost) no rest length; rest lengths that differ by a
//   few units in the last place (the builder's) are one double and a float offset per slot,
//   and a body of one node mass keeps one 1/m: what a scene does not vary costs no memory
//   traffic (a step of the builder's cloth moves 112 bytes a node: x and x_prev read and
//   written, 96, and 16 of rest lengths read; v at the end of a batch only).
// - Row sweep: the nodes of row r+1 are copied once into per-component row buffers (structure
//   of arrays), the spring forces of row r and of the rows r/r+1 go to small row buffers (in L1),
//   and each node of row r gathers its eight springs with fixed signs and is updated by Eq. 11
//   at once: every loop is unit-stride, branch-free and vectorised, with no scatter conflict.
// - Float where it holds: the spring vector r = x_i - x_j, l^2 - l0^2 and the lagged
//   displacement (x - x_prev) are formed in double (no cancellation on absolute positions or
//   small strains), then the force F = [k (l - l0) + d ((v_i - v_j) . e)] e is computed and
//   summed in float, with l - l0 = (l^2 - l0^2) / (l + l0); the update of Eq. 11 and the
//   positions stay double. Each force keeps a relative error ~1e-7 of itself; what that does to
//   a trajectory is measured against the double path in test_fast_path.cpp and in
//   docs/benchmarks.md.
// - Waves (one thread, bodies of kWaveNodes nodes and more): a batch sweeps kWaveLevels steps
//   in one pass over the rows, step s0 + L one row behind step s0 + L - 1, each with its own
//   row buffers (run_waves). A row is then read from memory once per wave instead of once per
//   step: it pays for bodies that do not fit the caches, and costs a little on those that do
//   (four sets of row buffers crowd the L1), hence kWaveNodes (docs/performance.md, "Measured
//   reasons"). The same bits as single steps.
// - Threads: rows are split into contiguous blocks, one per thread, sized by the threads'
//   measured speeds (RowBalance in thread_choice.h); each block first takes what it needs from
//   its neighbours' rows (copies of the boundary rows, the springs across the boundary), then
//   updates its rows in place, overwriting a row that a neighbour reads only once that
//   neighbour has said it read it (flags per block; every block owns at least one row). The
//   steps between two blow-up checks run as one batch (step_n): a block starts its next step
//   once its neighbours have updated the rows it reads, with no barrier between the steps.
//   Every spring force is computed by the same code from the same inputs and every node sums
//   its springs in the same order, so the result is bit-identical on any thread count. Whether
//   a batch runs on the threads or on the calling thread alone is measured and chosen as it
//   runs (thread_choice.h), so that a thread count that does not pay on this machine, at this
//   moment, costs little.
#pragma once

#include <Eigen/Core>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <new>
#include <utility>
#include <vector>

#include "fast_path/kernels.h"
#include "fast_path/line_vector.h"
#include "mass_spring_sim/core/model.h"
#include "fast_path/spring_row.h"
#include "fast_path/sweeper.h"
#include "fast_path/thread_choice.h"

namespace mass_spring_sim {

struct StepParams;
struct KernelTable;  // kernels.h

class GridKernel {
 public:
  GridKernel();
  ~GridKernel();
  GridKernel(const GridKernel&) = delete;
  GridKernel& operator=(const GridKernel&) = delete;

  // Takes the active springs (model node indices) if every one of them joins two nodes of one
  // cloth body on the grid offsets (0,1), (1,0), (1,1) or (1,-1), at most one spring per slot.
  // Returns false (and holds nothing) otherwise. Allocates; never called per step.
  bool build(const Model& model, const Springs& active);
  bool active() const { return !bodies_.empty(); }
  void clear();

  // One step of Eq. 11 for every node of the grid bodies: x_prev <- x, x <- u_{t+dt},
  // v <- (3 u_{t+dt} - 4 u_t + u_{t-dt}) / (2 dt). Prescribed nodes are left to the caller
  // (apply_prescribed). Returns false if a position became non-finite. Allocates nothing.
  bool step(const Model& model, const StepParams& params, Matrix3Xd& x,
            Matrix3Xd& x_prev, Matrix3Xd& v);

  // What a batch of steps does with the prescribed nodes after each step: fn(context, begin,
  // end) puts the prescribed nodes among the nodes [begin, end) at their targets
  // (apply_prescribed). Called for the nodes of each block by the thread that updated them.
  struct Prescribe {
    void (*fn)(void* context, int begin_node, int end_node) = nullptr;
    void* context = nullptr;
  };
  // `steps` steps as step(), each followed by `prescribe`. On the team, a batch is one phase:
  // the threads wait for their neighbours' blocks only (the rows they read), with no barrier
  // and nothing on the calling thread between the steps. The same bits as `steps` calls of
  // step(), each followed by apply_prescribed. Returns how many steps ended with every position
  // finite before the first that did not (`steps` if all did); it runs all `steps` either way.
  // v is written by the batch's last step only (the prescribed nodes' by `prescribe` at every
  // step): no step reads it, and its 24 bytes a node (written, so also read for ownership) were
  // written besides the 168 bytes a step then moved per node (112 since, see above).
  int step_n(const Model& model, const StepParams& params, Matrix3Xd& x,
             Matrix3Xd& x_prev, Matrix3Xd& v, int steps,
             const Prescribe& prescribe);
  // The same on arrays of 3 values a node (x, x_prev, v as Matrix3Xd stores them).
  int step_n(const Model& model, const StepParams& params, double* x, double* x_prev, double* v,
             int steps, const Prescribe& prescribe);

  // Threads the last step ran on: the team's, or 1 while ThreadChoice finds one thread faster.
  int last_step_threads() const { return sweeper_.last_step_threads(); }
  // For passes over the state between steps (Integrator::run_on_team): fn(context, t) for every
  // t < last_step_threads(), t = 0 on this thread, returning when all have returned; and the
  // thread whose block updated node n in the last step (0 for a node of no block).
  void run_on_team(void (*fn)(void*, int), void* context);
  int node_thread(int node) const;

  // Bytes held (parameters and row buffers), for the memory report.
  std::size_t bytes() const;

 private:
  // Spring families by grid offset of their ends (i at (r, c), j at (r + dr, c + dc)):
  // kH (0, 1), kV (1, 0), kD (1, 1), kA (1, -1); A is stored at (r, c - 1), the cell's corner.
  enum Family { kH = 0, kV = 1, kD = 2, kA = 3, kFamilies = 4 };
  using Params = FamilyParams;
  // n values of a block's arena (RowBuffers).
  template <typename T>
  using RowSpan = detail::Span<T>;
  // Row buffers of one block of rows (one per thread): node rows as structure of arrays, the
  // spring forces of the current row and of the row above, each padded by one slot at each end.
  // All of them lie one after the other in one arena of whole 4 kB pages (PageVector), so that
  // no line holds data of two blocks and no prefetch runs from one block's arena into another's
  // (line_vector.h), each on its own line pairs and at a distance from the next that is an odd
  // number of line pairs. The loops read and write up to 18 of them at once; as separate
  // allocations (2 kB apart for the 128^2 cloth) every other one started at the same address
  // modulo 4 kB; the arena was faster in some
  // periods and never slower (docs/performance.md, "Measured reasons").
  // The spans (kernels.h, GridRowSpans: x, w, cur, prev, accel), each padded past cols to
  // whole vectors (kLanes), point into the arena.
  struct alignas(kLinePair) RowBuffers : GridRowSpans {
    PageVector<double> arena;
  };
  struct GridBody {
    int first_node = 0, rows = 0, cols = 0;
    Params family[kFamilies];
    // Every node has 1/m = inv_mass_all [1/kg] (cloths given mass or node_mass; one given a
    // density is lumped by area): the gather reads no per-node mass, 8 bytes a node.
    bool uniform_mass = false;
    double inv_mass_all = 0.0;
    // Steps a batch on one thread sweeps together (run_waves), and their first row buffers.
    int wave_levels = 1, wave_first = 0;
  };
  // A block's rows [begin, end) of its body (sweeper.h). prepare_block puts row begin in slot 0
  // and, unless end is the last row, row end (which the next block updates) in slot 2.
  using Block = SweepBlock;
  static int tail_slot(const Block& b, const GridBody& g) { return b.end < g.rows ? 2 : -1; }

  using StepConstants = detail::StepConstants;

  void prepare_block(const Block& b, const StepConstants& k, RowBuffers& buf, const double* x,
                     const double* xp) const;
  // The neighbours' flags of one team step (nullptr: no neighbour, or no team): the sweep
  // waits for `upper` before it writes its first row and for `lower` before its last.
  struct Neighbours {
    const std::atomic<std::uint64_t>* upper = nullptr;
    const std::atomic<std::uint64_t>* lower = nullptr;
    std::uint64_t step = 0;
  };
  // v == nullptr: positions only, v left as it was (a step of a batch before its last).
  bool sweep_block(const Model& model, const StepConstants& k, const Block& b, RowBuffers& buf,
                   double* x, double* xp, double* v, const Neighbours& wait) const;
  // Rows [row_begin, row_end) of block b's sweep; `cur` is the slot of row row_begin, and the
  // slot of row row_end on return.
  bool sweep_rows(const Model& model, const StepConstants& k, const Block& b, RowBuffers& buf,
                  double* x, double* xp, double* v, const Neighbours& wait, int row_begin,
                  int row_end, int& cur) const;
  // n steps of every body on this thread, the body's wave_levels at a time in one pass over
  // the rows (grid_kernel.cpp); returns the steps before the first non-finite one.
  int run_waves(const Model& model, const StepConstants& k, double* x, double* xp, double* v,
                int n, const Prescribe& prescribe);
  static void size_row_buffers(int cols, RowBuffers& buf);
  void size_wave_buffers();
  void load_row(const KernelTable& kernels, const GridBody& g, int r, const double* x,
                const double* xp, bool damping, RowBuffers& buf, int slot) const;
  // Forces of the springs V, D, A between rows r and r + 1 (slots of their node rows) into
  // out[family - 1][component] at column + 1; zero when r is the last row.
  void lower_springs(const GridBody& g, int r, const StepConstants& k, const RowBuffers& buf,
                     int slot_r, int slot_next, RowSpan<float> (*out)[3]) const;

  std::vector<GridBody> bodies_;
  std::vector<RowBuffers> buffers_;   // one per block
  // Steps of a batch on one thread swept together (run_waves) on a body of at least kWaveNodes
  // nodes, and their row buffers: step L of a wave of body g at g.wave_first + L.
  static constexpr int kWaveLevels = 4, kMaxWaveLevels = 8, kWaveNodes = 300 * 300;
  std::vector<RowBuffers> wave_buffers_;
  // The blocks of rows, the team, the thread choice and the row shares (sweeper.h).
  BlockSweeper sweeper_;
 public:
  // Splits each body's rows into min(threads, rows) blocks, sizes their buffers and starts
  // threads - 1 workers. Allocates: called by CentralDifference::prepare (and when the thread
  // count changes).
  void make_blocks(int threads);
  // For the tests: setting the row shares of the team's threads (RowBalance::set_shares, then
  // the blocks follow), and the rows [begin, end) of body 0's block t.
  void set_row_shares(const double* shares) { sweeper_.set_shares(shares); }
  std::pair<int, int> block_rows(int t) const { return sweeper_.block_units(t); }
  // For the tests: the steps a batch on one thread sweeps together, on every body (1 to
  // kMaxWaveLevels; make_blocks chooses by the body's size), and body b's.
  void set_wave_levels(int levels);
  int wave_levels(int body) const { return bodies_[body].wave_levels; }
};

}  // namespace mass_spring_sim
