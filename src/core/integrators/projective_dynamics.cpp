// Projective dynamics for mass-spring systems (Liu, Bargteil, O'Brien and Kavan, "Fast
// simulation of mass-spring systems", ACM TOG 32(6), 2013).
// Implicit Euler as a minimisation: u_{t+dt} = argmin_x 1/(2 h^2) |x - y|_M^2 + E(x), with
// y = u_t + h v_t + h^2 g. For springs E = sum k/2 |x_i - x_j - d_s|^2 with |d_s| = l0, which
// splits into a local step (d_s = l0 (x_i - x_j)/|x_i - x_j|, per spring, exact) and a global
// step, the linear system (M/h^2 + c M/h + L) x = M y/h^2 + c M u_t/h + J d, whose matrix (L the
// stiffness-weighted graph Laplacian, the same for x, y and z) depends on topology and h only:
// it is factorised once (sparse Cholesky) in prepare() and re-used by every iteration of every
// step. The environmental damping C = cM is implicit. Spring damping d is not modelled: the
// method is numerically dissipative by itself (documented in the trade study).
// Prescribed nodes are eliminated: their positions move to the right-hand side.
// Cost per step: `projective_iterations` local passes over the springs and triangular solves
// with 3 right-hand sides. First order in time (it is backward Euler); unconditionally stable.
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <cmath>
#include <limits>
#include <utility>

#include "mass_spring_sim/core/forces.h"
#include "mass_spring_sim/core/integrator.h"
#include "multigrid.h"

namespace mass_spring_sim {

namespace {

using SparseMatrix = Eigen::SparseMatrix<double>;

class ProjectiveDynamics final : public Integrator {
 public:
  IntegratorType type() const override { return IntegratorType::kProjectiveDynamics; }
  double stable_omega_dt(double) const override { return std::numeric_limits<double>::infinity(); }

  void prepare(const Model& model, const Springs& springs, const StepParams& p, const State&,
               StepScratch& scratch) override {
    FreeNodeSystem sys =
        free_node_system(model, springs, scratch.fixed, p.dt_s, p.environment_damping_per_s, 0.0);
    compact_ = std::move(sys.compact);
    free_nodes_ = std::move(sys.free_nodes);
    const int nf = static_cast<int>(free_nodes_.size());
    const SparseMatrix& a = sys.a;
    if (nf > 0) llt_.compute(a);
    base_.setZero(nf, 3);
    rhs_.setZero(nf, 3);
    solution_.setZero(nf, 3);
  }

  bool step(const Model& model, const Springs& springs, const StepParams& p, State& s,
            StepScratch& scratch) override {
    const double h = p.dt_s;
    const double c = p.environment_damping_per_s;
    const int nf = static_cast<int>(free_nodes_.size());
    s.x_prev = s.x;
    // Inertial target y and the constant part of the right-hand side.
    for (int q = 0; q < nf; ++q) {
      const int i = free_nodes_[q];
      const double m = model.mass[i];
      const Eigen::Vector3d y = s.x.col(i) + h * s.v.col(i) + (h * h) * p.gravity_m_per_s2;
      base_.row(q) = (m / (h * h) * y + c * m / h * s.x.col(i)).transpose();
      s.x.col(i) = y;  // warm start
    }
    // Prescribed nodes sit at their targets during the iterations.
    for (int i : scratch.fixed_nodes) {
      if (s.alive[i] && (s.pinned[i] || s.grabbed[i])) s.x.col(i) = s.target.col(i);
    }
    for (int it = 0; it < p.projective_iterations && nf > 0; ++it) {
      rhs_ = base_;
      for (int k = 0; k < springs.size(); ++k) {
        const int i = springs.i[k], j = springs.j[k];
        // Local step: the closest spring of rest length l0 to the current one.
        const Eigen::Vector3d r = s.x.col(i) - s.x.col(j);
        const double l = r.norm();
        const Eigen::Vector3d d = l > kMinSpringLength
                                      ? Eigen::Vector3d(r * (springs.rest_length[k] / l))
                                      : Eigen::Vector3d::Zero();
        const double kk = springs.stiffness[k];
        const int a = compact_[i], b = compact_[j];
        // Global right-hand side J d, plus the fixed neighbours moved over from L x.
        if (a >= 0) rhs_.row(a) += (kk * d).transpose();
        if (b >= 0) rhs_.row(b) -= (kk * d).transpose();
        if (a >= 0 && b < 0) rhs_.row(a) += (kk * s.x.col(j)).transpose();
        if (b >= 0 && a < 0) rhs_.row(b) += (kk * s.x.col(i)).transpose();
      }
      solution_ = llt_.solve(rhs_);
      for (int q = 0; q < nf; ++q) s.x.col(free_nodes_[q]) = solution_.row(q).transpose();
    }
    for (int q = 0; q < nf; ++q) {
      const int i = free_nodes_[q];
      s.v.col(i) = (s.x.col(i) - s.x_prev.col(i)) / h;
    }
    apply_prescribed(s, scratch, h);
    s.time_s += h;
    s.step += 1;
    return all_finite(s.x);
  }

 private:
  std::vector<int> compact_;     // shape N: index among the free nodes, or -1
  std::vector<int> free_nodes_;  // shape N_free
  Eigen::SimplicialLLT<SparseMatrix> llt_;
  Eigen::MatrixXd base_, rhs_, solution_;  // N_free x 3
};

}  // namespace

std::unique_ptr<Integrator> make_projective_dynamics() {
  return std::make_unique<ProjectiveDynamics>();
}

}  // namespace mass_spring_sim
