// The fast paths' hot loops, once per instruction-set level (isa.h). kernels.cpp is compiled
// three times (CMakeLists.txt: mss_kernels_<level>, each with its own -march and MSS_ISA_NS),
// each copy in its own namespace, and each fills a KernelTable; the fast paths (grid_kernel.cpp,
// lattice_kernel.cpp) call the table of the level in use once per row or plane, never per node.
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

struct KernelTable {
  void (*spring_row)(int n, const SpringRowArgs& args);
  // Nodes [0, n) of x and x_prev (x, y, z per node) into component rows x[c] and, with
  // damping, w[c] = x - x_prev in float.
  void (*load_nodes)(int n, const double* x, const double* x_prev, bool damping,
                     double* const out_x[3], float* const out_w[3]);
  void (*grid_gather)(int cols, const GridGatherArgs& args);
  // sum[s] += double(to_j[s]) - double(to_i[s]) for s < n (the lattice's gather).
  void (*add_difference)(int n, const float* to_j, const float* to_i, double* sum);
  // accel[3 s + c] = dt2 (g[c] + f[c][s] / m_s) for s < n; inv_mass null: inv_mass_all.
  void (*lattice_accel)(int n, const double* const f[3], const double* inv_mass,
                        double inv_mass_all, double dt2, const double g[3], double* accel);
  // Returns 0 if some new position is not finite, else 1.
  int (*update)(int n, const UpdateArgs& args);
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
