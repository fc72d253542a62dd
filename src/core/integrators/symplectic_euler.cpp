// Symplectic (semi-implicit) Euler:
//   v_{t+dt} = v_t + dt a(u_t, v_t),   u_{t+dt} = u_t + dt v_{t+dt}.
// First order, symplectic. Eliminating v shows it is the central-difference recurrence with the
// lagged damping velocity, so it has the same stability limit, omega dt <= 2 (sqrt(1+xi^2) - xi),
// but its reported velocity is only first-order accurate and the environmental damping is
// explicit. Cost: one force pass per step, like central difference.
// Source: e.g. Hairer, Lubich and Wanner, Geometric Numerical Integration, 2006, ch. I.1.
#include <cmath>

#include "mass_spring_sim/core/integrator.h"

namespace mass_spring_sim {

namespace {

class SymplecticEuler final : public Integrator {
 public:
  IntegratorType type() const override { return IntegratorType::kSymplecticEuler; }
  bool explicit_environment_damping() const override { return true; }
  double stable_omega_dt(double xi) const override {
    return 2.0 * (std::sqrt(1.0 + xi * xi) - xi);
  }
  void prepare(const Model& model, const Springs&, const StepParams&, const State&,
               StepScratch&) override {
    a_.setZero(3, model.node_count());
  }
  bool step(const Model& model, const Springs& springs, const StepParams& p, State& s,
            StepScratch& scratch) override {
    accelerations(model, springs, p, s.x, s.v, scratch, a_);
    s.x_prev = s.x;
    s.v += p.dt_s * a_;
    s.x += p.dt_s * s.v;
    apply_prescribed(s, scratch, p.dt_s);
    s.time_s += p.dt_s;
    s.step += 1;
    return all_finite(s.x);
  }

 private:
  Matrix3Xd a_;
};

}  // namespace

std::unique_ptr<Integrator> make_symplectic_euler() { return std::make_unique<SymplecticEuler>(); }

}  // namespace mass_spring_sim
