// Smoothed-aggregation algebraic multigrid (Vanek, Mandel and Brezina, "Algebraic multigrid by
// smoothed aggregation for second and fourth order elliptic problems", Computing 56, 1996) for
// the scalar matrices of the large-step rungs: A = M (1/h^2 + c/h) + L, with L the graph Laplacian
// of the springs weighted by k + d/h, over the free nodes (prescribed ones eliminated). Its
// near-null space is the constant vector (a translation), which the aggregates' tentative
// prolongation holds exactly; one damped Jacobi pass smooths it.
//
// vbd (vertex_block_descent.cpp) uses it for a coarse-grid correction between its sweeps: the
// sweeps remove the error between neighbours, the correction the error that spans the body (the
// slow stretching modes a sweep moves by about one node). A bounds every spring's SPD-clamped
// Hessian from above (k e e^T + k max(0, 1 - l0/l)(I - e e^T) + (d/h) e e^T <= (k + d/h) I), so
// the correction P A_c^{-1} P^T r never overshoots the backward-Euler energy's quadratic model.
//
// Built once per prepare (it allocates); a correction allocates nothing. Private to the core.
#pragma once

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <cstdint>
#include <vector>

#include "mass_spring_sim/core/model.h"

namespace mass_spring_sim {

// The scalar system of the large-step rungs over the free nodes (fixed[i] = 1: prescribed, left
// out): A = M (1/h^2 + c/h) + L, L the springs' graph Laplacian with weights k + damping_per_h d
// (projective dynamics: 0; vbd: 1/h). compact[i] is node i's row, or -1.
struct FreeNodeSystem {
  std::vector<int> compact;     // shape N
  std::vector<int> free_nodes;  // shape N_free: the node of each row
  Eigen::SparseMatrix<double> a;
};
FreeNodeSystem free_node_system(const Model& model, const Springs& springs,
                                const std::vector<std::uint8_t>& fixed, double h_s,
                                double c_per_s, double damping_per_h);

class AggregationMultigrid {
 public:
  using Rows3 = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;
  using Sparse = Eigen::SparseMatrix<double, Eigen::RowMajor>;

  // a: symmetric positive definite, n x n. Coarsens until a level has at most `coarsest_size`
  // unknowns (solved there by a dense inverse) or stops shrinking (then, if that level is still
  // above 16 coarsest_size, keeps the finest level only: levels() == 1).
  void build(const Sparse& a, int coarsest_size = 64);
  // e = P_1 V(P_1^T r): the coarse-grid correction of the finest level for residuals r (n x 3),
  // with one V-cycle (symmetric Gauss-Seidel, one sweep before and after) for the coarse system.
  // Without a coarse level, e = 0.
  void coarse_correction(const Rows3& r, Rows3& e);
  // out = P c with c_J = sum_i P_iJ v_i / sum_i P_iJ: v's part on the coarse space, the
  // prolongation of its weighted average over each aggregate's support (a translation is kept).
  // Without a coarse level, out = v.
  void smooth_part(const Rows3& v, Rows3& out);
  int levels() const { return static_cast<int>(levels_.size()); }
  int size(int level) const { return static_cast<int>(levels_[level].a.rows()); }

 private:
  struct Level {
    Sparse a;      // this level's matrix
    Sparse p, pt;  // prolongation from the next coarser level, and its transpose
    Eigen::VectorXd inv_diag;
    Rows3 x, b, r;  // this level's unknowns, right-hand side, residual (sized at build)
  };
  void cycle(int level);

  std::vector<Level> levels_;
  Eigen::VectorXd inv_column_sum_;  // 1 / sum_i P_iJ of the first prolongation
  Eigen::MatrixXd coarsest_inverse_;
};

}  // namespace mass_spring_sim
