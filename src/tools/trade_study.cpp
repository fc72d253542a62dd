// The trade study's problems, runs, references and order checks (trade_study.h).
#include "trade_study.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iomanip>
#include <limits>
#include <memory>
#include <sstream>
#include <stdexcept>

#include "mass_spring_sim/core/scene.h"
#include "mass_spring_sim/core/settings.h"

namespace mass_spring_sim {
namespace trade {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
}  // namespace

const std::vector<Rung>& ladder() {
  // Orders, from the update formulas in src/core:
  // - central difference (central_difference.h): centred u'' and centred environment damping,
  //   second order; the spring damping velocity is lagged, (u_t - u_{t-dt}) / dt, first order.
  // - symplectic Euler: v first, then u with the new v; first order.
  // - velocity Verlet (integrators/velocity_verlet.cpp): the damping of a_{t+dt} sees the
  //   predictor v_t + dt a_t, an O(dt^2) error in a term weighted by dt / 2: still second order.
  // - RK4: fourth order, damping at each stage's velocity.
  // - implicit Euler: linearised backward Euler (one Newton step, CG to 1e-8), first order.
  // - projective dynamics: a fixed number of local/global iterations per step, so neither a
  //   converged backward Euler nor any other scheme of a definite order: none is claimed.
  // - vbd (integrators/vertex_block_descent.cpp): backward Euler by a fixed number of
  //   iterations (a multigrid correction and a Gauss-Seidel sweep of vertex block descent) per
  //   step: converged at the three smallest steps of every problem here, so first order like
  //   implicit Euler (measured before the multigrid, the sweeps alone were not: none claimed).
  // - bdf2 (the same file): BDF2 by the same iterations. Second order on every smooth problem of
  //   the full study (1.87 to 2.18), but its start takes a prescribed node as at rest before the
  //   run: where a drag begins with the run the first step's damping force is off by O(1) for
  //   one step, a first-order error that a short run shows (the quick drag_mid_5: 1.18). None
  //   claimed until the start knows the prescribed motion; test_integrators.cpp checks 2 on the
  //   oscillator.
  // Columns: order, with spring damping, of a period; unit, first factor, levels, quick levels.
  static const std::vector<Rung> kLadder = {
      {IntegratorType::kCentralDifference, 2, 1, 2, false, 0.9, 6, 3,
       "2; 1 with spring damping (lagged damping velocity)"},
      {IntegratorType::kSymplecticEuler, 1, 1, 2, false, 0.9, 6, 3,
       "1; 2 for a period (conjugate to Stormer-Verlet)"},
      {IntegratorType::kVelocityVerlet, 2, 2, 2, false, 0.9, 6, 3,
       "2 (the damping's predictor velocity costs no order)"},
      {IntegratorType::kRk4, 4, 4, 4, false, 0.9, 4, 3, "4"},
      {IntegratorType::kImplicitEuler, 1, 1, 0, true, 16, 8, 3,
       "1; none claimed for a period (its swing decays before the slope settles)"},
      {IntegratorType::kProjectiveDynamics, 0, 0, 0, true, 16, 8, 3,
       "none: fixed local/global iterations, not a converged backward Euler"},
      {IntegratorType::kVertexBlockDescent, 1, 1, 0, true, 16, 8, 3,
       "1 (backward Euler, converged at the smallest steps); none claimed for a period"},
      {IntegratorType::kBdf2, 0, 0, 0, true, 16, 8, 3,
       "none: 2 on smooth problems, but a drag that begins with the run starts it at first order"},
  };
  return kLadder;
}

const Rung& rung(IntegratorType type) {
  for (const Rung& r : ladder())
    if (r.type == type) return r;
  throw std::invalid_argument("trade study: integrator " + integrator_name(type) +
                              " is not on the ladder");
}

World make_world(const Problem& p) {
  Model model = build_model(parse_scene(p.yaml, p.name));
  if (p.edit_model) p.edit_model(model);
  World w(std::move(model));
  if (p.setup) p.setup(w);
  return w;
}

namespace {

std::string num(double v) {
  std::ostringstream s;
  s << std::setprecision(17) << v;
  return s.str();
}

// Max node distance between two records of sampled positions (same layout) [m].
double max_distance(const Record& a, const Record& b) {
  if (a.size() != b.size() || a.empty()) return kInf;
  double e = 0.0;
  for (std::size_t i = 0; i + 2 < a.size(); i += 3) {
    const double dx = a[i] - b[i], dy = a[i + 1] - b[i + 1], dz = a[i + 2] - b[i + 2];
    e = std::max(e, std::sqrt(dx * dx + dy * dy + dz * dz));
  }
  return std::isfinite(e) ? e : kInf;
}

void append_positions(const World& w, Record* r) {
  const Matrix3Xd& x = w.state().x;
  r->insert(r->end(), x.data(), x.data() + x.size());
}

// A cloth of rows x cols nodes over 1 m x 1 m (builders: node (r, c) = r cols + c at
// (c / (cols - 1), r / (rows - 1), 0)).
std::string cloth_yaml(const std::string& gravity, double c_env, int rows, int cols,
                       double mass, double k, double d, const std::string& pinned) {
  std::ostringstream y;
  y << "gravity: " << gravity << "\nenvironment_damping: " << num(c_env)
    << "\nprojective_iterations: 10\nvbd_iterations: 10\nbodies:\n"
    << "  - {name: c, type: cloth, rows: " << rows
    << ", cols: " << cols << ", mass: " << num(mass) << ", stiffness: " << num(k)
    << ", damping: " << num(d) << ", shear: {stiffness: " << num(0.4 * k)
    << ", damping: " << num(0.4 * d) << "}, pinned: " << pinned << "}\n";
  return y.str();
}

// Trajectory metric: positions at the sample instants, max node distance over the cloth's 1 m.
void trajectory_metric(Problem* p, int samples) {
  p->samples = samples;
  p->observe = [](const World& w, double, bool sample, Record* r) {
    if (sample) append_positions(w, r);
  };
  p->error = [](const Record& a, const Record& b) { return max_distance(a, b); };
  p->reference = Problem::Reference::kRk4Richardson;
}

// The oscillator: m y'' + (c m + d) y' + k y = 0, closed form.
Problem oscillator(bool quick) {
  // d / m = 4/s against c = 0.2/s: the lagged spring damping of central difference dominates
  // its error, first order.
  const double m = 0.5, k = 200.0, d = 2.0, c = 0.2, a0 = 0.05;
  const double w0 = std::sqrt(k / m), zeta = (c * m + d) / (2 * m * w0);
  const double wd = w0 * std::sqrt(1 - zeta * zeta);
  std::ostringstream y;
  y << "gravity: [0, 0, 0]\nenvironment_damping: " << num(c) << "\nprojective_iterations: 20\n"
    << "vbd_iterations: 10\n"
    << "bodies:\n  - {name: o, type: custom, nodes: [[0, 0, 0, 1], [" << num(1 + a0)
    << ", 0, 0, " << num(m) << "]], springs: [[0, 1, " << num(k) << ", " << num(d)
    << ", 1.0]], pinned: [0]}\n";
  Problem p;
  p.name = "oscillator";
  p.description = "one damped oscillator, spring damping d > 0 (closed form): "
                  "max |y - y_exact| / y0 over the run";
  p.yaml = y.str();
  p.duration_s = quick ? 0.5 : 2.0;
  p.observe = [=](const World& w, double t, bool, Record* r) {
    if (r->empty()) r->push_back(0.0);
    const double exact = a0 * std::exp(-zeta * w0 * t) *
                         (std::cos(wd * t) + zeta * w0 / wd * std::sin(wd * t));
    (*r)[0] = std::max((*r)[0], std::abs(w.state().x(0, 1) - 1.0 - exact) / a0);
  };
  p.error = [](const Record& a, const Record&) { return a.empty() ? kInf : a[0]; };
  p.reference = Problem::Reference::kClosedForm;
  p.closed_form_error = 1e-13;  // the closed form and the subtraction, in doubles
  p.implicit_extra_levels = 4;
  return p;
}

// Fixed-fixed chain, modes 1 and 3: u_i = A sum_n a_n sin(i n pi / (N + 1)) cos(w_n t),
// w_n = 2 sqrt(k/m) sin(n pi / (2 (N + 1))). The scene's positions carry 17 digits (6, the
// stream's default, put a 1e-6 m error into a 1e-3 m amplitude).
Problem chain_modes(bool quick) {
  const int N = 10;
  const double m = 0.05, k = 100.0, h = 0.1, amp = 1e-3;
  auto omega = [=](int n) { return 2 * std::sqrt(k / m) * std::sin(n * M_PI / (2.0 * (N + 1))); };
  auto shape = [=](int i, int n) { return std::sin(i * n * M_PI / (N + 1)); };
  std::ostringstream y;
  y << "gravity: [0, 0, 0]\nprojective_iterations: 20\nvbd_iterations: 10\nbodies:\n"
    << "  - name: chain\n"
    << "    type: custom\n    nodes: [";
  for (int i = 0; i <= N + 1; ++i) {
    y << (i ? ", " : "") << "[" << num(i * h + amp * (shape(i, 1) + 0.5 * shape(i, 3)))
      << ", 0, 0, " << num(m) << "]";
  }
  y << "]\n    springs: [";
  for (int i = 0; i <= N; ++i) {
    y << (i ? ", " : "") << "[" << i << ", " << i + 1 << ", " << num(k) << ", 0, " << num(h)
      << "]";
  }
  y << "]\n    pinned: [0, " << N + 1 << "]\n";
  const double period = 2 * M_PI / omega(1);
  Problem p;
  p.name = "chain_modes";
  p.description = "fixed-fixed chain, modes 1 + 3, undamped (exact modal solution): "
                  "max |u - u_exact| / amplitude over the run";
  p.yaml = y.str();
  p.duration_s = (quick ? 1.0 : 2.0) * period;
  p.observe = [=](const World& w, double t, bool, Record* r) {
    if (r->empty()) r->push_back(0.0);
    for (int i = 1; i <= N; ++i) {
      const double exact = amp * (shape(i, 1) * std::cos(omega(1) * t) +
                                  0.5 * shape(i, 3) * std::cos(omega(3) * t));
      (*r)[0] = std::max((*r)[0], std::abs(w.state().x(0, i) - i * h - exact) / amp);
    }
  };
  p.error = [](const Record& a, const Record&) { return a.empty() ? kInf : a[0]; };
  p.reference = Problem::Reference::kClosedForm;
  p.closed_form_error = 1e-12;  // 17-digit positions (1e-16 m) over a 1e-3 m amplitude, summed
  p.implicit_extra_levels = 4;
  return p;
}

// A cloth hanging in the x-y plane (gravity along -y) from its top-left corner, the top-right
// corner dragged at constant velocity V from t = 0 (it starts with V: the path x0 + V t is
// smooth and the corner's own velocity agrees with it, so no method sees a kink).
Problem drag(const std::string& label, double k, int n, double horizon_s) {
  const Eigen::Vector3d vel(0.4, 0.0, 0.3);  // m/s
  const int corner = n * n - 1, anchor = n * (n - 1);
  Problem p;
  p.name = "drag_" + label + "_" + std::to_string(n);
  std::ostringstream d;
  d << "cloth " << n << "x" << n << ", 0.1 kg, k = " << k << " N/m, hanging from a corner, the "
    << "other top corner dragged at 0.5 m/s: max node distance to the reference over "
    << horizon_s << " s, per m of cloth";
  p.description = d.str();
  p.yaml = cloth_yaml("[0, -9.81, 0]", 0.5, n, n, 0.1, k, 0.0, "[" + std::to_string(anchor) + "]");
  p.duration_s = horizon_s;
  p.edit_model = [=](Model& m) { m.initial_velocities.col(corner) = vel; };
  p.setup = [=](World& w) {
    const Eigen::Vector3d x0 = w.state().x.col(corner);
    if (!w.grab("c", corner, x0)) throw std::runtime_error(p.name + ": grab failed");
  };
  auto x0 = std::make_shared<Eigen::Vector3d>(
      Eigen::Vector3d(1.0, 1.0, 0.0));  // node (n-1, n-1) of a 1 m cloth at the origin
  p.drive = [=](World& w, double t_next) {
    w.grab("c", corner, *x0 + vel * t_next);
  };
  trajectory_metric(&p, 5);
  return p;
}

// Swing period of a cloth hanging from its top row, released tilted (a rigid rotation about the
// top edge, so no spring is stretched): the centroid's z crosses zero every half period.
// Crossing times come from cubic Hermite interpolation of (z, z') between the steps (an O(dt^4)
// interpolation, below every method's error); period = 2 (t_last - t_first) / (crossings - 1).
Problem swing(bool quick) {
  const int n = 6;
  (void)quick;
  const double k = 1000.0, tilt = 0.1;
  std::ostringstream pinned;
  pinned << "[";
  for (int c = 0; c < n; ++c) pinned << (c ? ", " : "") << n * (n - 1) + c;
  pinned << "]";
  Problem p;
  p.name = "swing_period";
  std::ostringstream d;
  d << "cloth " << n << "x" << n << ", k = " << k << " N/m, undamped, hanging from its top row, "
    << "released tilted 0.1 rad: relative error of the centroid's swing period";
  p.description = d.str();
  p.yaml = cloth_yaml("[0, -9.81, 0]", 0.0, n, n, 0.1, k, 0.0, pinned.str());
  p.duration_s = 3.0;  // four crossings of the centroid
  p.edit_model = [=](Model& m) {
    for (int i = 0; i < m.initial_positions.cols(); ++i) {
      const double arm = 1.0 - m.initial_positions(1, i);  // below the top edge (y = 1 m)
      m.initial_positions(1, i) = 1.0 - arm * std::cos(tilt);
      m.initial_positions(2, i) = arm * std::sin(tilt);
    }
  };
  // Record: [t, z, z'] of the last call, then the crossing times.
  p.observe = [](const World& w, double t, bool, Record* r) {
    const double z = w.state().x.row(2).mean(), zd = w.state().v.row(2).mean();
    if (r->empty()) {
      *r = {t, z, zd};
      return;
    }
    const double t0 = (*r)[0], z0 = (*r)[1], m0 = (*r)[2], h = t - t0;
    if ((z0 < 0) != (z < 0)) {
      auto hermite = [&](double s) {
        const double s2 = s * s, s3 = s2 * s;
        return (2 * s3 - 3 * s2 + 1) * z0 + (s3 - 2 * s2 + s) * h * m0 + (-2 * s3 + 3 * s2) * z +
               (s3 - s2) * h * zd;
      };
      double lo = 0.0, hi = 1.0;
      for (int it = 0; it < 60; ++it) {
        const double mid = 0.5 * (lo + hi);
        if ((hermite(mid) < 0) == (z0 < 0)) lo = mid; else hi = mid;
      }
      r->push_back(t0 + 0.5 * (lo + hi) * h);
    }
    (*r)[0] = t, (*r)[1] = z, (*r)[2] = zd;
  };
  p.error = [](const Record& a, const Record& b) {
    const std::size_t ka = a.size() > 3 ? a.size() - 3 : 0, kb = b.size() > 3 ? b.size() - 3 : 0;
    const std::size_t kk = std::min(ka, kb);
    if (kk < 3) return kInf;  // swing damped away (numerical dissipation): no period
    const double pa = 2 * (a[3 + kk - 1] - a[3]) / static_cast<double>(kk - 1);
    const double pb = 2 * (b[3 + kk - 1] - b[3]) / static_cast<double>(kk - 1);
    return std::abs(pa - pb) / pb;
  };
  p.reference = Problem::Reference::kRk4Richardson;
  p.invariant_metric = true;
  p.implicit_extra_levels = 3;
  return p;
}

// Energy of an undamped free cloth, pre-stretched: E is conserved exactly by the equations, so
// max |E - E0| / E0 over the run is the method's error with an exact reference.
Problem energy(bool quick) {
  Problem p;
  p.name = "energy_drift";
  p.description = "undamped free cloth 8x8, k = 1000 N/m, stretched 5 %: "
                  "max |E - E0| / E0 over the run (E0 exact)";
  p.yaml = cloth_yaml("[0, 0, 0]", 0.0, 8, 8, 0.1, 1000.0, 0.0, "[]");
  p.duration_s = quick ? 1.0 : 10.0;
  // Not order-checked: a uniform stretch of a free cloth excites its modes up to the top one, so
  // steps near the stability limit are not in the asymptotic range (RK4 damps those modes, the
  // implicit methods dissipate nearly all the energy at any step of the study).
  p.smooth = false;
  p.edit_model = [](Model& m) { m.initial_positions *= 1.05; };
  // Record: [E0, max relative deviation].
  p.observe = [](const World& w, double, bool, Record* r) {
    const double e = w.diagnostics().total_energy_j();
    if (r->empty()) {
      *r = {e, 0.0};
      return;
    }
    (*r)[1] = std::max((*r)[1], std::abs(e - (*r)[0]) / (*r)[0]);
  };
  p.error = [](const Record& a, const Record&) { return a.size() < 2 ? kInf : a[1]; };
  p.reference = Problem::Reference::kClosedForm;
  p.closed_form_error = 1e-13;  // energy sums in doubles over the cloth's springs
  return p;
}

// The settled drape: a damped cloth hanging from two corners, run for T; error = max node
// distance to the static equilibrium. Every method whose fixed point is f(x) = 0 reaches the
// same shape, so what is left at T is the settling, not an order: not order-checked.
Problem drape(bool quick) {
  const int n = quick ? 6 : 8;
  Problem p;
  p.name = "drape";
  std::ostringstream d;
  d << "cloth " << n << "x" << n << ", k = 10 N/m, c = 4/s, hanging from two corners: max node "
    << "distance to the static equilibrium after the run, per m of cloth";
  p.description = d.str();
  p.yaml = cloth_yaml("[0, 0, -9.81]", 4.0, n, n, 0.1, 10.0, 0.0,
                      "[0, " + std::to_string(n - 1) + "]");
  p.duration_s = quick ? 2.0 : 4.0;
  p.smooth = false;
  p.observe = [](const World& w, double, bool sample, Record* r) {
    if (sample) {
      r->clear();
      append_positions(w, r);
    }
  };
  p.error = [](const Record& a, const Record& b) { return max_distance(a, b); };
  p.reference = Problem::Reference::kEquilibrium;
  p.equilibrium_step_s = 0.05;
  return p;
}

// A stiff damped cloth released flat from two corners, settling: the trajectory over 0.1 s.
Problem stiff_settle() {
  Problem p;
  p.name = "stiff_settle";
  p.description = "stiff cloth 8x8, k = 1e5 N/m with spring damping d = 1 N s/m, released flat "
                  "from two corners: max node distance to the reference over 0.1 s, per m";
  p.yaml = cloth_yaml("[0, 0, -9.81]", 0.5, 8, 8, 0.1, 1.0e5, 1.0, "[0, 7]");
  p.duration_s = 0.1;
  trajectory_metric(&p, 5);
  // Central difference carries its velocity in u_t - u_{t-dt}, so every rounding of u (eps |u|,
  // four of them in Eq. 11 as src/core/central_difference.cpp evaluates it) feeds all later
  // steps: measured, its error here grew from 2.2e-8 at T/41280 to 1.5e-7 at T/82560 and
  // 2.6e-7 at T/165120, and at T/41280 rose to 1.9e-7 with the cloth moved 7.5 m from the
  // origin. Its three smallest steps stop at T/20640, above that floor.
  p.rung_extra_levels = {{IntegratorType::kCentralDifference, -1}};
  return p;
}

}  // namespace

std::vector<Problem> problems(bool quick) {
  std::vector<Problem> out;
  out.push_back(oscillator(quick));
  out.push_back(chain_modes(quick));
  if (quick) {
    out.push_back(drag("mid", 1000.0, 5, 0.1));
    out.push_back(swing(true));
    return out;
  }
  out.push_back(drape(false));
  out.push_back(swing(false));
  // Three stiffness-to-mass ratios spanning 10^4 (k / m = 100, 1e4, 1e6 per kg of cloth) and
  // two resolutions.
  // two resolutions. The dragged corner at the two softer ratios; the stiff one is the settling
  // cloth below (a dragged corner at k = 1e5 N/m gave no RK4 reference that converged).
  for (int n : {8, 16}) {
    out.push_back(drag("soft", 10.0, n, 0.25));
    Problem mid = drag("mid", 1000.0, n, 0.25);
    // The cloth, released flat, rings in its stretching modes (up to w ~ 2 / dt_cr) for the
    // whole run. Backward Euler damps a mode by about w^2 h / 2 per second: until w^2 h T << 1
    // for the modes that carry the ringing, its error is their amplitude, a plateau (measured:
    // 1.1e-2 from dt = 0.4 to 0.1 dt_cr on the 8x8 cloth, first order from 0.025 dt_cr on). The
    // 16x16 cloth's top modes are twice as fast: still 2.1e-2 to 1.4e-2 from 0.12 to
    // 0.0075 dt_cr, beyond the steps this study can afford.
    if (n == 8) {
      mid.implicit_extra_levels = 3;
    } else {
      mid.implicit_order_checked = false;
      mid.implicit_order_note =
          "orders not checked for the unconditionally stable rungs: their error is the damping "
          "of the ringing stretching modes down to 0.0075 dt_cr (a plateau, 2.1e-2 to 1.4e-2)";
      mid.description += " (" + mid.implicit_order_note + ")";
      // Symplectic Euler's phase error in those modes: asymptotic from about 0.007 dt_cr.
      mid.rung_extra_levels = {{IntegratorType::kSymplecticEuler, 4}};
    }
    out.push_back(mid);
  }
  out.push_back(energy(false));
  out.push_back(stiff_settle());
  return out;
}

std::vector<long long> step_counts(const Problem& p, const Rung& r, double unit_s, bool quick) {
  const double largest = r.first_factor * unit_s;
  long long n0 = static_cast<long long>(std::ceil(p.duration_s / largest));
  n0 = std::max<long long>(n0, 1);
  n0 = ((n0 + p.samples - 1) / p.samples) * p.samples;
  std::vector<long long> out;
  int levels = r.levels + (r.unit_is_cd_critical ? p.implicit_extra_levels : 0);
  for (const auto& [type, extra] : p.rung_extra_levels)
    if (type == r.type) levels += extra;
  for (int l = 0; l < levels; ++l) out.push_back(n0 << l);
  if (quick) out.erase(out.begin(), out.end() - std::min<int>(r.levels_quick, levels));
  return out;
}

Run run_once(const Problem& p, IntegratorType type, long long steps, double cd_critical_s,
             const Record* reference, Record* record) {
  World w = make_world(p);
  w.set_integrator(type);
  const double dt = p.duration_s / static_cast<double>(steps);
  w.set_time_step(dt);
  Run run;
  run.type = type;
  run.steps = steps;
  run.dt_s = dt;
  run.dt_over_cd_critical = dt / cd_critical_s;
  Record rec;
  const long long every = steps / p.samples;
  p.observe(w, 0.0, false, &rec);
  double stepping_s = 0.0;
  for (long long n = 0; n < steps; ++n) {
    const double t_next = static_cast<double>(n + 1) * dt;
    const auto t0 = std::chrono::steady_clock::now();
    if (p.drive) p.drive(w, t_next);
    const bool ok = w.step();
    stepping_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (!ok) {
      run.stable = false;
      break;
    }
    p.observe(w, t_next, (n + 1) % every == 0, &rec);
  }
  if (run.stable && !w.check_stability()) run.stable = false;  // short runs end with the check
  run.end_time_s = w.state().time_s;
  run.cpu_per_sim_s = stepping_s / p.duration_s;
  run.error = run.stable ? p.error(rec, reference ? *reference : rec) : kInf;
  if (!std::isfinite(run.error)) run.error = kInf;
  if (record) *record = std::move(rec);
  return run;
}

double observed_order(const std::vector<Run>& runs) {
  if (runs.size() < 2) return kNaN;
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (const Run& r : runs) {
    if (!r.stable || !(r.error > 0) || !std::isfinite(r.error)) return kNaN;
    const double x = std::log(r.dt_s), y = std::log(r.error);
    sx += x, sy += y, sxx += x * x, sxy += x * y;
  }
  const double n = static_cast<double>(runs.size());
  return (n * sxy - sx * sy) / (n * sxx - sx * sx);
}

namespace {

// The reference of `p` into *ref (a closed form leaves it empty), its own error into
// res->reference_error; returns what it is, for the study's tables. `rk4_unit`: the step unit
// of the RK4 rung.
std::string reference_solution(const Problem& p, double rk4_unit, ProblemResult* res,
                               Record* ref) {
  std::ostringstream note;
  if (p.reference == Problem::Reference::kClosedForm) {
    res->reference_error = p.closed_form_error;
    note << "closed form (rounding bound " << p.closed_form_error << ")";
  } else if (p.reference == Problem::Reference::kRk4Richardson) {
    const Rung& r4 = rung(IntegratorType::kRk4);
    const long long n = step_counts(p, r4, rk4_unit, false).back() * p.reference_refinement;
    Record coarse;
    run_once(p, IntegratorType::kRk4, n, res->cd_critical_s, nullptr, &coarse);
    const Run fine = run_once(p, IntegratorType::kRk4, 2 * n, res->cd_critical_s, nullptr, ref);
    // Richardson: for a fourth-order method |x_h - x_{h/2}| 16/15 bounds the error of x_h,
    // stated here for the finer x_{h/2} as well (conservative by 16).
    res->reference_error = fine.stable ? p.error(coarse, *ref) * 16.0 / 15.0 : kInf;
    note << "rk4 at T/" << n << " and T/" << 2 * n << ", Richardson error |x_h - x_h/2| 16/15";
  } else {
    // Implicit Euler for 4T and 8T: both settle to the same fixed point f(x) = 0, the longer
    // closer to it than the distance between the two (the approach is geometric).
    Problem first_p = p, second_p = p;
    first_p.duration_s = 4 * p.duration_s;
    second_p.duration_s = 8 * p.duration_s;
    const long long n =
        static_cast<long long>(std::ceil(first_p.duration_s / p.equilibrium_step_s - 1e-9));
    Record first;
    run_once(first_p, IntegratorType::kImplicitEuler, n, res->cd_critical_s, nullptr, &first);
    const Run second = run_once(second_p, IntegratorType::kImplicitEuler, 2 * n,
                                res->cd_critical_s, nullptr, ref);
    res->reference_error = second.stable ? p.error(first, *ref) : kInf;
    note << "static equilibrium: implicit Euler at " << p.equilibrium_step_s
         << " s for 4T and 8T, error bounded by their distance";
  }
  return note.str();
}

}  // namespace

ProblemResult run_problem(const Problem& p, bool quick,
                          const std::function<void(const std::string&)>& progress) {
  ProblemResult res;
  res.problem = p;
  World probe = make_world(p);
  res.cd_critical_s = probe.critical_time_step_s();
  for (int s = 0; s < probe.active_springs().size(); ++s)
    if (probe.active_springs().damping[static_cast<std::size_t>(s)] > 0) res.spring_damping = true;
  auto unit_of = [&](const Rung& r) {
    if (r.unit_is_cd_critical) return res.cd_critical_s;
    World w = make_world(p);
    w.set_integrator(r.type);
    return w.critical_time_step_s();
  };
  auto say = [&](const std::string& line) {
    if (progress) progress(line);
  };

  // The reference first: the runs are judged against it.
  Record ref;
  const Rung& r4 = rung(IntegratorType::kRk4);
  res.reference_note = reference_solution(p, unit_of(r4), &res, &ref);

  {
    std::ostringstream s;
    s << p.name << ": reference " << res.reference_note << ": error " << res.reference_error;
    say(s.str());
  }

  for (const Rung& r : ladder()) {
    std::vector<Run> mine;
    for (long long steps : step_counts(p, r, unit_of(r), quick)) {
      Run run = run_once(p, r.type, steps, res.cd_critical_s, &ref, nullptr);
      std::ostringstream s;
      s << std::left << std::setw(14) << p.name << " " << std::setw(20) << integrator_name(r.type)
        << " dt = T/" << steps << " = " << std::setprecision(3) << run.dt_s << " s  error = "
        << run.error << (run.stable ? "" : "  (unstable)");
      say(s.str());
      mine.push_back(run);
      res.runs.push_back(run);
    }
    OrderCheck oc;
    oc.type = r.type;
    oc.nominal = p.invariant_metric ? r.order_invariant
                 : res.spring_damping ? r.order_damped : r.order;
    const std::vector<Run> last(mine.end() - std::min<std::size_t>(3, mine.size()), mine.end());
    oc.observed = observed_order(last);
    oc.checked = p.smooth && oc.nominal > 0 && (p.implicit_order_checked || !r.unit_is_cd_critical);
    oc.ok = !oc.checked || (std::isfinite(oc.observed) &&
                            std::abs(oc.observed - oc.nominal) <= kOrderTolerance);
    res.orders.push_back(oc);
  }
  res.smallest_error = kInf;
  for (const Run& r : res.runs)
    if (r.stable && r.error > 0) res.smallest_error = std::min(res.smallest_error, r.error);
  res.reference_ok = std::isfinite(res.reference_error) &&
                     res.reference_error * kReferenceMargin <= res.smallest_error;
  return res;
}

}  // namespace trade
}  // namespace mass_spring_sim
