// The fast paths' hot loops, once per instruction-set level (isa.h). kernels.cpp is compiled
// three times (CMakeLists.txt: mss_kernels_<level>, each with its own -march and MSS_ISA_NS),
// each copy in its own namespace, and each fills a KernelTable; the fast paths call the table of
// the level in use once per run of rows of a block (grid_kernel.cpp, grid_sweep) or once per
// plane and family (lattice_kernel.cpp), never per node.
// Only plain pointers cross: no std:: or Eigen type is instantiated in the copies, so no inline
// function compiled for one level can stand in for another's (the build checks the copies' symbols,
// cmake/check_isa_objects.cmake). Internal to the core.
#pragma once

namespace mass_spring_sim {

namespace detail {
// n values of a fast path's buffer arena (row or plane buffers), not owned.
template <typename T>
struct Span {
  T* p = nullptr;
  int n = 0;
  T* data() const { return p; }
  T* begin() const { return p; }
  T* end() const { return p + n; }
};
}  // namespace detail

// A family's parameters as the kernels read them (FamilyParams in spring_row.h keeps the
// arrays; its view points into them, at slot 0): per slot k and d unless uniform, rest lengths
// l0 or (l0 null) l0_base + l0_offset.
struct FamilyView {
  const float* k = nullptr;  // N/m
  const float* d = nullptr;  // N s/m
  float k_all = 0.0f, d_all = 0.0f;
  bool uniform = true;  // k_all and d_all for every spring; l0 <= l0_present: no spring
  const double* l0 = nullptr;  // m
  const float* l0_offset = nullptr;
  double l0_base = 0.0, l0_present = 0.0;
};

// One row of n springs of a family (spring_row.h): end i of spring s at entry ci + s of the
// component rows xi[c] (positions [m]) and wi[c] (x - x_prev [m], read with damping only), end
// j at entry cj + s of xj and wj, its parameters at slot param_offset + s of the family, the
// force on j [N] to entry shift + s of out[c]. Only pointers to the callers' arrays: the
// kernel reads them (a third of a small row's time went to copying them into one struct).
struct SpringRowArgs {
  const detail::Span<double>* xi;
  const detail::Span<double>* xj;
  const detail::Span<float>* wi;
  const detail::Span<float>* wj;
  const detail::Span<float>* out;
  const FamilyView* family;
  int ci, cj, param_offset, shift;
  float inv_dt;  // 1/s, for the lagged velocity
  bool damping;
};

// The gather of the cloth's row (grid_kernel.cpp): the row buffers of the springs (entry c + 1
// is column c), then dt^2 (g + f / m) per degree of freedom, (x, y, z) per node.
struct GridGatherArgs {
  // [family][component]: H, V, D, A of row r; V, D, A from row r - 1 [N]
  const detail::Span<float> (*cur)[3] = nullptr;
  const detail::Span<float> (*prev)[3] = nullptr;
  const double* inv_mass = nullptr;  // 1/m per node [1/kg], or null: inv_mass_all for each
  double inv_mass_all = 0.0;
  double dt2 = 0.0;     // s^2
  double g[3] = {};     // m/s^2
  double* accel = nullptr;  // out, 3 per node [m]
};

// The update of Eq. 11 over n degrees of freedom (spring_row.h's constants).
struct UpdateArgs {
  const double* accel = nullptr;  // dt^2 (g + f / m) [m]
  double* x = nullptr;
  double* x_prev = nullptr;
  double* v = nullptr;  // null: v not written
  double prev_factor = 1.0, inv_denominator = 1.0, half_inv_dt = 0.0;
};

// The row buffers of one block of the grid path (grid_kernel.h, RowBuffers), each span padded
// past cols to whole vectors.
struct GridRowSpans {
  detail::Span<double> x[3][3];  // [slot][component]: x, y, z of a node row [m]
  detail::Span<float> w[3][3];   // [slot][component]: x - x_prev of that row [m]
  detail::Span<float> cur[4][3];   // [family][component]: H, V, D, A springs of row r [N]
  detail::Span<float> prev[3][3];  // V, D, A of row r - 1 [N]
  detail::Span<double> accel;      // dt^2 (g + f / m) of row r [m], (x, y, z) per node
};

// Rows [row_begin, row_end) of a block [block_begin, block_end) of a cloth's sweep, as
// GridKernel::sweep_rows describes it, in one call: row r + 1 loaded (slots 0 and 1 alternate,
// the block's last row from `tail_slot`, where its prepare put it), the springs of row r and
// down to row r + 1, the gather and Eq. 11 for row r, the spring rows of r moved to `prev`.
struct GridSweepArgs {
  GridRowSpans* buf = nullptr;
  const FamilyView* family[4] = {};  // H, V, D, A (at slot 0); null: no spring of the family
  int rows = 0, cols = 0, row_begin = 0, row_end = 0, block_begin = 0, block_end = 0;
  int tail_slot = -1;  // the slot of row block_end; -1 when block_end is the last row
  // The body's first node's entries, 3 per node; v null: not written. inv_mass: 1/m per node
  // of the body [1/kg], or null: inv_mass_all for each.
  double* x = nullptr;
  double* x_prev = nullptr;
  double* v = nullptr;
  const double* inv_mass = nullptr;
  double inv_mass_all = 0.0;
  // The step's constants (spring_row.h, StepConstants).
  double dt2 = 0.0, prev_factor = 1.0, inv_denominator = 1.0, half_inv_dt = 0.0;
  double g[3] = {};
  float inv_dt = 0.0f;
  bool damping = false;
  // Called before row block_begin is written (0) and before row block_end - 1 (1): the
  // neighbour that reads that row must have read it. Null: no waits.
  void (*wait)(void* context, int which) = nullptr;
  void* wait_context = nullptr;
};

struct KernelTable {
  void (*spring_row)(int n, const SpringRowArgs& args);
  // Nodes [0, n) of x and x_prev (x, y, z per node) into component rows x[c] and, with
  // damping, w[c] = x - x_prev in float.
  void (*load_nodes)(int n, const double* x, const double* x_prev, bool damping,
                     double* const out_x[3], float* const out_w[3]);
  // sum[s] += double(to_j[s]) - double(to_i[s]) for s < n (the lattice's gather).
  void (*add_difference)(int n, const float* to_j, const float* to_i, double* sum);
  // accel[3 s + c] = dt2 (g[c] + f[c][s] / m_s) for s < n; inv_mass null: inv_mass_all.
  void (*lattice_accel)(int n, const double* const f[3], const double* inv_mass,
                        double inv_mass_all, double dt2, const double g[3], double* accel);
  // Returns 0 if some new position is not finite, else 1.
  int (*update)(int n, const UpdateArgs& args);
  // The grid path's rows (GridSweepArgs); *cur: the slot of row row_begin, on return that of
  // row row_end. Returns 0 if some new position is not finite, else 1.
  int (*grid_sweep)(const GridSweepArgs& args, int* cur);
};

// The table of each level (kernels.cpp), and the one in use (isa.cpp).
namespace isa_baseline {
extern const KernelTable kTable;
}
namespace isa_avx2 {
extern const KernelTable kTable;
}
namespace isa_avx512 {
extern const KernelTable kTable;
}
const KernelTable& active_kernels();

}  // namespace mass_spring_sim
