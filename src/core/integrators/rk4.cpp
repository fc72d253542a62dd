// Classical fourth-order Runge-Kutta on the first-order system (u' = v, v' = a(u, v)).
// Fourth order; not symplectic (a slow energy drift, damping-like for oscillations). Stability
// on the imaginary axis: omega dt <= 2 sqrt(2) ~ 2.83; with damping we use
// 2 sqrt(2) (sqrt(1+xi^2) - xi), which stays inside the RK4 region.
// Cost: four force passes per step and eight stored fields (k1..k4 for u and v).
// Source: e.g. Hairer, Norsett and Wanner, Solving Ordinary Differential Equations I, II.1.
#include <cmath>

#include "mass_spring_sim/core/integrator.h"

namespace mass_spring_sim {

namespace {

class Rk4 final : public Integrator {
 public:
  IntegratorType type() const override { return IntegratorType::kRk4; }
  bool explicit_environment_damping() const override { return true; }
  double stable_omega_dt(double xi) const override {
    return 2.0 * std::sqrt(2.0) * (std::sqrt(1.0 + xi * xi) - xi);
  }
  void prepare(const Model& model, const Springs&, const StepParams&, const State&,
               StepScratch&) override {
    const int n = model.node_count();
    for (Matrix3Xd* m : {&kx_[0], &kx_[1], &kx_[2], &kx_[3], &kv_[0], &kv_[1], &kv_[2],
                                &kv_[3], &xt_, &vt_}) {
      m->setZero(3, n);
    }
  }
  bool step(const Model& model, const Springs& springs, const StepParams& p, State& s,
            StepScratch& scratch) override {
    const double h = p.dt_s;
    // Stage k: kx = v(stage), kv = a(stage); stages at t, t + h/2, t + h/2, t + h.
    kx_[0] = s.v;
    accelerations(model, springs, p, s.x, s.v, scratch, kv_[0]);
    const double c[3] = {0.5 * h, 0.5 * h, h};
    for (int k = 1; k < 4; ++k) {
      xt_ = s.x + c[k - 1] * kx_[k - 1];
      vt_ = s.v + c[k - 1] * kv_[k - 1];
      kx_[k] = vt_;
      accelerations(model, springs, p, xt_, vt_, scratch, kv_[k]);
    }
    s.x_prev = s.x;
    s.x += (h / 6.0) * (kx_[0] + 2.0 * kx_[1] + 2.0 * kx_[2] + kx_[3]);
    s.v += (h / 6.0) * (kv_[0] + 2.0 * kv_[1] + 2.0 * kv_[2] + kv_[3]);
    apply_prescribed(s, scratch, h);
    s.time_s += h;
    s.step += 1;
    return all_finite(s.x);
  }

 private:
  Matrix3Xd kx_[4], kv_[4], xt_, vt_;
};

}  // namespace

std::unique_ptr<Integrator> make_rk4() { return std::make_unique<Rk4>(); }

}  // namespace mass_spring_sim
