// The fast path of the central-difference step (Eqs. 1-2 and 11) for cube bodies whose springs
// all lie on the builder's lattice: node (i, j, k) = (k ny1 + j) nx1 + i, springs between
// neighbours of a cell (edges, face diagonals, space diagonals; paper Fig. 2). Chosen by
// CentralDifference::prepare when the grid fast path (grid_kernel.h) does not apply and every
// active spring is such a spring; anything else takes the general gather path.
//
// The grid fast path's layout in one dimension more (grid_kernel.h says why each part pays):
// - A spring joins node a to node a + o with o > 0 one of 13 offsets: 4 within a plane of
//   constant k, (1, 0), (0, 1), (1, 1) and (-1, 1) in (i, j), and 9 to the next plane, (di, dj)
//   in {-1, 0, 1}^2. Each is a family of its own, its parameters stored at slot a (the builder's
//   uniform families keep one k and one d, their rest lengths one double and a float offset;
//   spring_row.h); slots without a spring (on the faces of the block, cut or torn springs) give
//   no force. No index arrays.
// - Plane sweep: plane k + 1 is copied once into per-component plane buffers (structure of
//   arrays), the spring forces within plane k and from plane k to k + 1 go to plane-sized force
//   buffers, and each node of plane k gathers its 26 springs with fixed signs and is updated by
//   Eq. 11 at once: every loop unit-stride and vectorised, with no scatter conflict.
// - Float where it holds, as the grid fast path (spring_row.h): positions and the update stay
//   double. Accuracy against the double path: test_fast_path.cpp.
// - Threads: the planes are split into contiguous blocks, one per thread, sized by the threads'
//   measured speeds (RowBalance), as the grid fast path splits rows: each block first reads what
//   it needs of its neighbours' planes (a copy of the plane above its last, the plane below its
//   first and the springs from it), then updates its planes in place, its first and last only
//   once the neighbour that reads it has said it has (BlockFlags, thread_team.h). Every spring
//   force comes from the same inputs by the same code and every node sums its springs in the
//   same order: bit-identical on any thread count and any split. Whether a batch runs on the
//   team or on the calling thread is measured as it runs (ThreadChoice).
// The same step as the general path (central_difference.cpp) up to float rounding of the forces.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <utility>
#include <vector>

#include "fast_path/grid_kernel.h"
#include "fast_path/line_vector.h"
#include "mass_spring_sim/core/model.h"
#include "fast_path/spring_row.h"
#include "fast_path/sweeper.h"
#include "fast_path/thread_choice.h"

namespace mass_spring_sim {

struct StepParams;
struct KernelTable;  // kernels.h

class LatticeKernel {
 public:
  LatticeKernel();
  ~LatticeKernel();
  LatticeKernel(const LatticeKernel&) = delete;
  LatticeKernel& operator=(const LatticeKernel&) = delete;

  // Takes the active springs if every body with nodes is a cube on the builder's lattice and
  // every spring joins two nodes of one cube at one of the 13 offsets, at most one per slot.
  // Returns false (and holds nothing) otherwise. Allocates; never called per step.
  bool build(const Model& model, const Springs& active);
  bool active() const { return !bodies_.empty(); }
  void clear();

  // Splits each body's planes into min(threads, planes) blocks, sizes their plane buffers and
  // starts threads - 1 workers. Allocates: called by CentralDifference::prepare, and by step_n
  // when the thread count changes.
  void make_blocks(int threads);

  // `steps` steps of Eq. 11 for every node of the cubes on params.threads threads (or on this
  // thread while that is measured faster), as GridKernel::step_n: x_prev <- x, x <- u_{t+dt}, v
  // written by the last step, each block's nodes given to `prescribe` after each step. Returns
  // the steps before the first that made a position non-finite (`steps` if none did); runs all
  // of them either way. Allocates nothing once the blocks are made.
  int step_n(const Model& model, const StepParams& params, Matrix3Xd& x,
             Matrix3Xd& x_prev, Matrix3Xd& v, int steps,
             const GridKernel::Prescribe& prescribe);
  // The same on arrays of 3 values a node (x, x_prev, v as Matrix3Xd stores them).
  int step_n(const Model& model, const StepParams& params, double* x, double* x_prev, double* v,
             int steps, const GridKernel::Prescribe& prescribe);
  // Threads the last batch ran on.
  int last_step_threads() const { return sweeper_.last_step_threads(); }
  // For the tests: the planes' shares of the team's threads (RowBalance::set_shares, the blocks
  // follow), and the planes [begin, end) of body 0's block t.
  void set_plane_shares(const double* shares) { sweeper_.set_shares(shares); }
  std::pair<int, int> block_planes(int t) const { return sweeper_.block_units(t); }

  // Bytes held (parameters and plane buffers), for the memory report.
  std::size_t bytes() const;
  // For the tests: the families of body b that hold springs (of kFamilies).
  int families(int body) const;

  static constexpr int kInPlane = 4, kAcross = 9, kFamilies = kInPlane + kAcross;

 private:
  // n values of the plane buffers' arena.
  template <typename T>
  using Span = detail::Span<T>;
  struct LatticeBody {
    int first_node = 0;
    int nx1 = 0, ny1 = 0, planes = 0;  // nodes along i, j and k
    int plane = 0;                     // nodes in a plane, nx1 ny1
    // Family f: a spring from slot a to node a + offset[f] (across: plane + offset[f]).
    FamilyParams family[kFamilies];
    int offset[kFamilies] = {};
    bool uniform_mass = false;
    double inv_mass_all = 0.0;  // [1/kg] when uniform_mass (not a cube lumped by volume)
    // The families with springs, in the order the gather sums them.
    int present[kFamilies] = {};
    int present_count = 0;
  };
  // Plane buffers of one body, in one arena of whole pages (PageVector); every span has `pad`
  // zero entries before and after it (the reads at negative and past-the-end offsets).
  struct Buffers {
    PageVector<double> arena;
    int pad = 0;
    // Slots 0 and 1 alternate; slot 2 holds the plane above the block's last (prepare).
    Span<double> x[3][3];        // [slot][component]: a plane's positions [m]
    Span<float> w[3][3];         // [slot][component]: its x - x_prev [m]
    Span<float> in[kInPlane][3];  // springs within plane k, force on the far end [N]
    Span<float> cur[kAcross][3];  // springs from plane k to k + 1 [N]
    Span<float> prev[kAcross][3];  // springs from plane k - 1 to k [N]
    Span<double> sum[3];          // f per node of plane k [N]
    Span<double> accel;           // dt^2 (g + f / m), (x, y, z) per node [m]
  };
  // A block's planes [begin, end) of its body (sweeper.h).
  using Block = SweepBlock;
  using StepConstants = detail::StepConstants;

  void size_buffers(const LatticeBody& g, Buffers& buf) const;
  void load_plane(const KernelTable& kernels, const LatticeBody& g, int k, const double* x,
                  const double* xp, bool damping, Buffers& buf, int slot) const;
  // What block b reads of its neighbours' planes: its first plane (slot 0), the plane below it
  // and the springs from there (slot 1, prev), and the plane above its last (slot 2).
  void prepare(const Block& b, const StepConstants& c, Buffers& buf, const double* x,
               const double* xp) const;
  // Block b's planes; before it writes its first plane it waits for `below` to have prepared
  // `step`, before its last for `above` (nullptr: no neighbour, or no team).
  int sweep(const Model& model, const StepConstants& c, const Block& b, Buffers& buf, double* x,
            double* xp, double* v, const BlockFlags* below, const BlockFlags* above,
            std::uint64_t step) const;

  std::vector<LatticeBody> bodies_;
  std::vector<Buffers> buffers_;  // one per block
  // The blocks of planes, the team, the thread choice and the plane shares (sweeper.h).
  BlockSweeper sweeper_;
};

}  // namespace mass_spring_sim
