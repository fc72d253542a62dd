// Velocity Verlet:
//   u_{t+dt} = u_t + dt v_t + dt^2/2 a_t
//   v_{t+dt} = v_t + dt/2 (a_t + a_{t+dt})
// Second order, symplectic without damping; the same positions as central difference, with a
// second-order velocity. With velocity-dependent forces a_{t+dt} needs v_{t+dt}: we use the
// predictor v* = v_t + dt a_t in the damping (explicit), which keeps the method second order.
// Stability: omega dt <= 2 undamped. With damping ratio xi the predictor doubles the damping's
// effect: the step of u'' = -omega^2 u - 2 xi omega u' (the state u, v, a) has a spectral radius
// <= 1 up to omega dt = 2 (sqrt(1 + (2 xi)^2) - 2 xi), the lagged-damping bound of central
// difference with 2 xi for xi (0.52 for xi = 0.9, against 0.89 there; found numerically from the
// eigenvalues and measured in test_integrators.cpp). With the central-difference bound, the
// 128^2 benchmark cloth (top-mode xi about 0.9) blew up at its automatic step.
// Cost: one force pass per step and one stored acceleration field (3N doubles).
// Source: Swope, Andersen, Berens and Wilson, J. Chem. Phys. 76 (1982) 637.
#include <cmath>

#include "mass_spring_sim/core/integrator.h"

namespace mass_spring_sim {

namespace {

class VelocityVerlet final : public Integrator {
 public:
  IntegratorType type() const override { return IntegratorType::kVelocityVerlet; }
  bool explicit_environment_damping() const override { return true; }
  double stable_omega_dt(double xi) const override {
    return 2.0 * (std::sqrt(1.0 + 4.0 * xi * xi) - 2.0 * xi);
  }
  void prepare(const Model& model, const Springs& springs, const StepParams& p, const State& s,
               StepScratch& scratch) override {
    a_.setZero(3, model.node_count());
    a_next_.setZero(3, model.node_count());
    v_pred_.setZero(3, model.node_count());
    accelerations(model, springs, p, s.x, s.v, scratch, a_);
  }
  // a_t is the acceleration at the predictor velocity of the last step, not at v_t: it cannot be
  // recomputed from the State, so a saved state carries it.
  std::vector<Matrix3Xd> carried() const override { return {a_}; }
  void set_carried(const std::vector<Matrix3Xd>& fields) override { a_ = fields.at(0); }
  bool step(const Model& model, const Springs& springs, const StepParams& p, State& s,
            StepScratch& scratch) override {
    const double dt = p.dt_s;
    s.x_prev = s.x;
    s.x += dt * s.v + (0.5 * dt * dt) * a_;
    // Prescribed nodes first, so that the new forces see them where they are.
    apply_prescribed(s, scratch, dt);
    v_pred_ = s.v + dt * a_;
    for (int n : scratch.fixed_nodes) v_pred_.col(n) = s.v.col(n);
    accelerations(model, springs, p, s.x, v_pred_, scratch, a_next_);
    for (int n = 0; n < model.node_count(); ++n) {
      if (!scratch.fixed[n]) s.v.col(n) += (0.5 * dt) * (a_.col(n) + a_next_.col(n));
    }
    a_.swap(a_next_);
    s.time_s += dt;
    s.step += 1;
    return all_finite(s.x);
  }

 private:
  Matrix3Xd a_, a_next_, v_pred_;
};

}  // namespace

std::unique_ptr<Integrator> make_velocity_verlet() { return std::make_unique<VelocityVerlet>(); }

}  // namespace mass_spring_sim
