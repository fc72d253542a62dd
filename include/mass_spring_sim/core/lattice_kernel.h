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
// - One thread: the cubes of the shipped scenes and benchmarks have 125 to 4913 nodes, a step of
//   the 16^3 cube about 100 us.
// The same step as the general path (central_difference.cpp) up to float rounding of the forces.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <vector>

#include "mass_spring_sim/core/grid_kernel.h"
#include "mass_spring_sim/core/line_vector.h"
#include "mass_spring_sim/core/model.h"
#include "mass_spring_sim/core/spring_row.h"

namespace mass_spring_sim {

struct StepParams;

class LatticeKernel {
 public:
  // Takes the active springs if every body with nodes is a cube on the builder's lattice and
  // every spring joins two nodes of one cube at one of the 13 offsets, at most one per slot.
  // Returns false (and holds nothing) otherwise. Allocates; never called per step.
  bool build(const Model& model, const Springs& active);
  bool active() const { return !bodies_.empty(); }
  void clear();

  // `steps` steps of Eq. 11 for every node of the cubes, each followed by `prescribe` over all
  // nodes, as GridKernel::step_n on one thread: x_prev <- x, x <- u_{t+dt}, v written by the
  // last step. Returns the steps before the first that made a position non-finite (`steps` if
  // none did); runs all of them either way. Allocates nothing.
  int step_n(const Model& model, const StepParams& params, Eigen::Matrix3Xd& x,
             Eigen::Matrix3Xd& x_prev, Eigen::Matrix3Xd& v, int steps,
             const GridKernel::Prescribe& prescribe);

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
    double inv_mass_all = 0.0;  // [1/kg] when uniform_mass
    // The families with springs, in the order the gather sums them.
    int present[kFamilies] = {};
    int present_count = 0;
  };
  // Plane buffers of one body, in one arena of whole pages (PageVector); every span has `pad`
  // zero entries before and after it (the reads at negative and past-the-end offsets).
  struct Buffers {
    PageVector<double> arena;
    int pad = 0;
    Span<double> x[2][3];        // [slot][component]: a plane's positions [m]
    Span<float> w[2][3];         // [slot][component]: its x - x_prev [m]
    Span<float> in[kInPlane][3];  // springs within plane k, force on the far end [N]
    Span<float> cur[kAcross][3];  // springs from plane k to k + 1 [N]
    Span<float> prev[kAcross][3];  // springs from plane k - 1 to k [N]
    Span<double> sum[3];          // f per node of plane k [N]
    Span<double> accel;           // dt^2 (g + f / m), (x, y, z) per node [m]
  };
  using StepConstants = detail::StepConstants;

  void load_plane(const LatticeBody& g, int k, const double* x, const double* xp, bool damping,
                  Buffers& buf, int slot) const;
  int sweep(const Model& model, const StepConstants& c, const LatticeBody& g, Buffers& buf,
            double* x, double* xp, double* v) const;

  std::vector<LatticeBody> bodies_;
  std::vector<Buffers> buffers_;  // one per body
};

}  // namespace mass_spring_sim
