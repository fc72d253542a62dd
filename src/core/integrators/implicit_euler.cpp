// Linearised backward Euler (Baraff and Witkin, "Large steps in cloth simulation", SIGGRAPH 1998):
//   (M - dt D - dt^2 K) dv = dt (f_t + dt K v_t),
//   v_{t+dt} = v_t + dv,   u_{t+dt} = u_t + dt v_{t+dt}
// with K = df/du and D = df/dv at (u_t, v_t). Here, per spring (e = current direction, l, l0):
//   -df_i/du_i = k [e e^T + max(0, 1 - l0/l) (I - e e^T)],   -df_i/dv_i = d e e^T,
// and the environmental damping -c M. The geometric term is clamped at zero in compression, as
// Baraff and Witkin and later Choi and Ko (2002) do, so that the matrix stays symmetric positive
// definite and conjugate gradients apply. Prescribed nodes have dv = 0 (identity rows).
// First order; unconditionally stable for this linearisation, and strongly dissipative at large
// steps (it damps the high modes: what makes it stable costs accuracy).
// Cost per step: one assembly over the springs into a fixed sparse pattern (built in prepare) and
// a Jacobi-preconditioned conjugate-gradient solve (tolerance 1e-8), typically tens of sparse
// matrix-vector products. Eigen's solver allocates its work vectors on each solve: the one
// method of the ladder whose step allocates.
#include <Eigen/IterativeLinearSolvers>
#include <Eigen/SparseCore>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "mass_spring_sim/core/forces.h"
#include "mass_spring_sim/core/integrator.h"
#include "spring_block.h"

namespace mass_spring_sim {

namespace {

using SparseMatrix = Eigen::SparseMatrix<double>;

class ImplicitEuler final : public Integrator {
 public:
  IntegratorType type() const override { return IntegratorType::kImplicitEuler; }
  double stable_omega_dt(double) const override { return std::numeric_limits<double>::infinity(); }

  void prepare(const Model& model, const Springs& springs, const StepParams&, const State&,
               StepScratch&) override {
    const int n = model.node_count();
    std::vector<Eigen::Triplet<double>> triplets;
    triplets.reserve(9 * (n + 2 * springs.size()));
    auto block = [&](int bi, int bj) {
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) triplets.emplace_back(3 * bi + r, 3 * bj + c, 0.0);
    };
    for (int i = 0; i < n; ++i) block(i, i);
    for (int s = 0; s < springs.size(); ++s) {
      block(springs.i[s], springs.j[s]);
      block(springs.j[s], springs.i[s]);
    }
    a_.resize(3 * n, 3 * n);
    a_.setFromTriplets(triplets.begin(), triplets.end());
    a_.makeCompressed();
    // Where each 3x3 block lives in the value array, so that assembly is a plain indexed add.
    auto offsets = [&](int bi, int bj) {
      std::array<int, 9> o{};
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c)
          o[3 * r + c] = static_cast<int>(&a_.coeffRef(3 * bi + r, 3 * bj + c) - a_.valuePtr());
      return o;
    };
    diag_.resize(n);
    for (int i = 0; i < n; ++i) diag_[i] = offsets(i, i);
    off_ij_.resize(springs.size());
    off_ji_.resize(springs.size());
    for (int s = 0; s < springs.size(); ++s) {
      off_ij_[s] = offsets(springs.i[s], springs.j[s]);
      off_ji_[s] = offsets(springs.j[s], springs.i[s]);
    }
    rhs_.setZero(3 * n);
    dv_.setZero(3 * n);
    kv_.setZero(3, n);
  }

  // The conjugate-gradient warm start (the last dv, 3N): it changes the iterates' rounding.
  std::vector<Matrix3Xd> carried() const override {
    return {Eigen::Map<const Matrix3Xd>(dv_.data(), 3, dv_.size() / 3)};
  }
  void set_carried(const std::vector<Matrix3Xd>& fields) override {
    dv_ = Eigen::Map<const Eigen::VectorXd>(fields.at(0).data(), fields.at(0).size());
  }
  bool step(const Model& model, const Springs& springs, const StepParams& p, State& s,
            StepScratch& scratch) override {
    const double h = p.dt_s;
    const double c = p.environment_damping_per_s;
    const int n = model.node_count();
    const std::vector<std::uint8_t>& fixed = scratch.fixed;
    double* values = a_.valuePtr();
    std::fill(values, values + a_.nonZeros(), 0.0);
    kv_.setZero();
    for (int i = 0; i < n; ++i) {
      // M (1 + h c) on free nodes; identity on prescribed ones (dv = 0).
      const double d = fixed[i] ? 1.0 : model.mass[i] * (1.0 + h * c);
      for (int r = 0; r < 3; ++r) values[diag_[i][4 * r]] += d;
    }
    for (int k = 0; k < springs.size(); ++k) {
      const int i = springs.i[k], j = springs.j[k];
      const Eigen::Vector3d r = s.x.col(i) - s.x.col(j);
      const double l = r.norm();
      if (l < kMinSpringLength) continue;
      const Eigen::Vector3d e = r / l;
      const Eigen::Matrix3d ee = e * e.transpose();
      const Eigen::Matrix3d stiff = spring_stiffness_block(
          springs.stiffness[k], springs.rest_length[k], r, l, /*clamp=*/true);
      // B = h D + h^2 K, added as [B -B; -B B] over the spring's two nodes.
      const Eigen::Matrix3d b = (h * springs.damping[k]) * ee + (h * h) * stiff;
      const Eigen::Vector3d kdv = stiff * (s.v.col(i) - s.v.col(j));
      kv_.col(i) += kdv;
      kv_.col(j) -= kdv;
      for (int q = 0; q < 9; ++q) {
        const double bq = b(q / 3, q % 3);
        if (!fixed[i]) values[diag_[i][q]] += bq;
        if (!fixed[j]) values[diag_[j][q]] += bq;
        if (!fixed[i] && !fixed[j]) {
          values[off_ij_[k][q]] -= bq;
          values[off_ji_[k][q]] -= bq;
        }
      }
    }
    // rhs = h (f_t - h K v_t), f_t = spring forces (Eqs. 1-2 at v_t) + m g - c m v_t.
    scratch.force.setZero();
    add_spring_forces_at_velocity(springs, s.x, s.v, p.spring_damping, scratch.force);
    for (int i = 0; i < n; ++i) {
      if (fixed[i]) {
        rhs_.segment<3>(3 * i).setZero();
        continue;
      }
      const Eigen::Vector3d f = scratch.force.col(i) +
                                model.mass[i] * (p.gravity_m_per_s2 - c * s.v.col(i));
      rhs_.segment<3>(3 * i) = h * (f - h * kv_.col(i));
    }
    solver_.setTolerance(1e-8);
    solver_.setMaxIterations(std::max(100, 3 * n));
    solver_.compute(a_);
    dv_ = solver_.solveWithGuess(rhs_, dv_);
    s.x_prev = s.x;
    Eigen::Map<Eigen::VectorXd>(s.v.data(), 3 * n) += dv_;
    s.x += h * s.v;
    apply_prescribed(s, scratch, h);
    s.time_s += h;
    s.step += 1;
    return all_finite(s.x);
  }

 private:
  SparseMatrix a_;
  std::vector<std::array<int, 9>> diag_, off_ij_, off_ji_;
  Eigen::VectorXd rhs_, dv_;
  Matrix3Xd kv_;
  Eigen::ConjugateGradient<SparseMatrix, Eigen::Lower | Eigen::Upper> solver_;
};

}  // namespace

std::unique_ptr<Integrator> make_implicit_euler() { return std::make_unique<ImplicitEuler>(); }

}  // namespace mass_spring_sim
