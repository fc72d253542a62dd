#include "mass_spring_sim/core/world.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <sstream>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "hash.h"
#include "mass_spring_sim/core/forces.h"
#include "mass_spring_sim/core/isa.h"
#include "stability.h"
#include "stages/blowup.h"
#include "stages/body_contact.h"
#include "stages/contact.h"
#include "stages/reactions.h"
#include "stages/tearing.h"

namespace mass_spring_sim {

namespace {

std::string node_name(const Model& model, int b, int node) {
  std::ostringstream s;
  s << "node " << node << " of body '" << model.bodies[b].name << "'";
  return s.str();
}

// dst[0, n) = src[0, n). On x86 with streaming stores, which write around the caches: the
// snapshot is read only on a roll-back, and a copy through the caches both read every line of it
// from memory first and evicted the state that the next steps work on. The caller orders the
// stores (stream_fence) before another thread may read dst.
void copy_streaming(double* __restrict dst, const double* __restrict src, std::size_t n) {
  std::size_t i = 0;
#if defined(__SSE2__)
  for (; i < n && reinterpret_cast<std::uintptr_t>(dst + i) % 16 != 0; ++i) dst[i] = src[i];
  for (; i + 2 <= n; i += 2) _mm_stream_pd(dst + i, _mm_loadu_pd(src + i));
#endif
  for (; i < n; ++i) dst[i] = src[i];
}

void stream_fence() {
#if defined(__SSE2__)
  _mm_sfence();
#endif
}

}  // namespace

World::World(Model model)
    : model_(std::move(model)),
      integrator_(make_integrator(model_.settings.integrator)),
      monitor_(std::make_unique<BlowUpMonitor>(model_)) {
  isa_level();  // the kernels' level chosen (throws IsaError on a bad MASS_SPRING_SIM_ISA)
  d_.integrator = model_.settings.integrator;
  d_.projective_iterations = model_.settings.projective_iterations;
  threads_ = model_.settings.threads;
  fast_path_enabled_ = model_.settings.fast_path;
  d_.stiffness_scale.assign(model_.bodies.size(), 1.0);
  d_.damping_scale.assign(model_.bodies.size(), 1.0);
  d_.environment_damping_per_s = model_.settings.environment_damping_per_s;
  d_.safety_factor = model_.settings.safety_factor;
  d_.time_step_auto = model_.settings.time_step_auto;
  d_.time_step_s =
      d_.time_step_auto ? model_.settings.max_time_step_s : model_.settings.time_step_s;
  const int n = model_.node_count();
  scratch_.force.setZero(3, n);
  scratch_.fixed_nodes.reserve(n);
  scratch_.fixed.assign(n, 0);
  active_.i.reserve(model_.springs.size());
  active_.j.reserve(model_.springs.size());
  active_.stiffness.reserve(model_.springs.size());
  active_.damping.reserve(model_.springs.size());
  active_.rest_length.reserve(model_.springs.size());
  active_index_.reserve(model_.springs.size());
  live_triangles_.reserve(model_.triangles.size());
  reset();
}

World::World(World&&) noexcept = default;
World& World::operator=(World&&) noexcept = default;
World::~World() = default;

void World::reset() {
  const int n = model_.node_count();
  d_.state.x = model_.initial_positions;
  d_.state.v = model_.initial_velocities;
  d_.state.x_prev = d_.state.x;
  d_.state.target = d_.state.x;
  d_.state.time_s = 0.0;
  d_.state.step = 0;
  d_.state.pinned = model_.initially_pinned;
  d_.state.alive.assign(n, 1);
  d_.state.grabbed.assign(n, 0);
  d_.state.spring_alive.assign(model_.springs.size(), 1);
  for (int i = 0; i < n; ++i) {
    if (d_.state.pinned[i]) d_.state.v.col(i).setZero();
  }
  live_triangles_.clear();
  for (std::size_t t = 0; t < model_.triangles.size(); ++t) {
    live_triangles_.push_back(static_cast<int>(t));
  }
  instability_ = InstabilityReport{};
  d_.monitor.instability_events = 0;
  d_.recovery_scale = 1.0;
  torn_.clear();
  contact_loads_.clear();
  body_loads_.clear();
  contact_nodes_.clear();
  d_.obstacle_poses.assign(model_.obstacles.size(), Pose3d::Identity());
  d_.time_step_auto = model_.settings.time_step_auto;
  if (!d_.time_step_auto) d_.time_step_s = model_.settings.time_step_s;
  rebuild_active_springs();
  rebuild_fixed_nodes();
  on_change();
  restart_scheme();
  take_snapshot();
}

// ---------------------------------------------------------------------------------------------
// Time step

StepParams World::step_params() const {
  StepParams p;
  p.dt_s = d_.time_step_s;
  p.environment_damping_per_s = d_.environment_damping_per_s;
  p.gravity_m_per_s2 = model_.settings.gravity_m_per_s2;
  p.projective_iterations = d_.projective_iterations;
  p.vbd_iterations = model_.settings.vbd_iterations;
  p.vbd_multigrid = model_.settings.vbd_multigrid;
  p.threads = threads_;
  p.spring_damping = spring_damping_;  // cached with the active springs
  p.fast_path = fast_path_enabled_;
  return p;
}

double World::auto_time_step_s() const {
  return d_.recovery_scale * std::min(d_.safety_factor * d_.stability.critical_time_step_s,
                                    model_.settings.max_time_step_s);
}

std::string World::recover() {
  const double old_dt = d_.time_step_s;
  d_.recovery_scale = std::max(d_.recovery_scale * 0.5, 1.0 / 64.0);
  d_.time_step_auto = true;
  on_change();
  if (d_.time_step_s >= old_dt) {  // the re-estimate alone did not shrink the step: force it
    d_.time_step_s = 0.5 * old_dt;
    restart_scheme();
    take_snapshot();
  }
  std::ostringstream m;
  m << "recovered: time step " << old_dt << " s -> " << d_.time_step_s << " s (critical "
    << d_.stability.critical_time_step_s << " s)";
  return m.str();
}

void World::on_change() {
  d_.stability = estimate_critical_time_step(active_, model_.mass, scratch_.fixed, d_.state.x,
                                           model_.settings.time_step_bound);
  // The integrator's own limit (central difference: Eq. 9 with the damping correction).
  const double omega = d_.stability.omega_max_rad_per_s;
  if (omega > 0.0 && integrator_->explicit_environment_damping()) {
    d_.stability.damping_ratio += d_.environment_damping_per_s / (2.0 * omega);
  }
  d_.stability.critical_time_step_s =
      omega > 0.0 ? integrator_->stable_omega_dt(d_.stability.damping_ratio) / omega
                  : std::numeric_limits<double>::infinity();
  if (d_.time_step_auto && auto_time_step_s() != d_.time_step_s) {
    d_.time_step_s = auto_time_step_s();
    restart_scheme();
  } else {
    integrator_->prepare(model_, active_, step_params(), d_.state, scratch_);
  }
  reset_energy_reference();
  // Roll-back must never undo an operation: the last good state is the one just changed.
  take_snapshot();
}

void World::restart_scheme() {
  const StepParams params = step_params();
  integrator_->prepare(model_, active_, params, d_.state, scratch_);
  integrator_->restart(model_, active_, params, d_.state, scratch_);
}

void World::set_integrator(IntegratorType type) {
  integrator_ = make_integrator(type);
  d_.integrator = type;
  on_change();
  restart_scheme();
  take_snapshot();
}

Status World::check_integrator(const std::string& name, IntegratorType* type) {
  IntegratorType parsed;
  if (!parse_integrator(name, &parsed)) {
    return Status::error("integrator: unknown integrator '" + name + "' (expected one of: " +
                         integrator_names() + ")");
  }
  if (type) *type = parsed;
  return Status::success();
}

Status World::set_integrator(const std::string& name) {
  IntegratorType type;
  if (Status st = check_integrator(name, &type); !st) return st;
  set_integrator(type);
  return Status::success();
}

Status World::set_threads(int threads) {
  if (Status st = check_threads(threads); !st) return st;
  threads_ = threads;
  // The fast path splits its rows per thread when prepared: no allocation in the next step.
  integrator_->prepare(model_, active_, step_params(), d_.state, scratch_);
  return Status::success();
}

void World::set_fast_path(bool enabled) {
  fast_path_enabled_ = enabled;
  integrator_->prepare(model_, active_, step_params(), d_.state, scratch_);
}

Status World::set_projective_iterations(int iterations) {
  if (Status st = check_projective_iterations(iterations); !st) return st;
  d_.projective_iterations = iterations;
  return Status::success();
}

Status World::set_time_step(double dt_s, std::string* warning) {
  if (Status st = check_time_step(dt_s); !st) return st;
  d_.time_step_auto = false;
  if (warning) {
    warning->clear();
    if (dt_s > d_.stability.critical_time_step_s) {
      std::ostringstream m;
      m << "time step " << dt_s << " s is above the estimated critical time step "
        << d_.stability.critical_time_step_s << " s: the scheme may be unstable";
      *warning = m.str();
    }
  }
  if (dt_s != d_.time_step_s) {
    d_.time_step_s = dt_s;
    restart_scheme();
    take_snapshot();
  }
  return Status::success();
}

void World::set_time_step_auto() {
  d_.time_step_auto = true;
  on_change();
}

int World::substeps_for(double outer_step_s) const {
  const double dt = auto_time_step_s();
  if (!(outer_step_s > 0.0) || !(dt > 0.0)) return 1;
  // Saturates instead of overflowing int (a scene of enormous stiffness has a tiny step).
  const double n = std::ceil(outer_step_s / dt - 1e-9);
  if (!(n < static_cast<double>(std::numeric_limits<int>::max()))) {
    return std::numeric_limits<int>::max();
  }
  return std::max(1, static_cast<int>(n));
}

// ---------------------------------------------------------------------------------------------
// Stepping

void World::take_snapshot() {
  // The 3 x N arrays are copied by node chunks on the threads of the last step, each chunk by
  // the thread whose cache holds it: one thread reading them all moved every cache line across
  // the cores, a few hundred microseconds at 128^2. Everything else by assignment, so that no
  // field of State is ever left out: the big arrays are swapped out of both states first (a
  // swap of Eigen's buffers, no allocation), then swapped back.
  Matrix3Xd State::*const kArrays[] = {&State::x, &State::x_prev, &State::v,
                                              &State::target};
  constexpr int kCount = sizeof(kArrays) / sizeof(kArrays[0]);
  for (auto a : kArrays) {
    if ((snapshot_.*a).cols() != (d_.state.*a).cols()) {  // the first snapshot of the world
      snapshot_ = d_.state;
      return;
    }
  }
  Matrix3Xd held[kCount][2];  // empty: no allocation
  for (int i = 0; i < kCount; ++i) {
    held[i][0].swap(d_.state.*kArrays[i]);
    held[i][1].swap(snapshot_.*kArrays[i]);
  }
  snapshot_ = d_.state;
  for (int i = 0; i < kCount; ++i) {
    (d_.state.*kArrays[i]).swap(held[i][0]);
    (snapshot_.*kArrays[i]).swap(held[i][1]);
  }
  monitor_->assign_chunk_threads(*integrator_, model_.node_count(), nullptr);
  struct Copy {
    World* w;
    Matrix3Xd State::*const* arrays;
    int count;
  } copy{this, kArrays, kCount};
  integrator_->run_on_team(
      [](void* context, int t) {
        const Copy& p = *static_cast<const Copy*>(context);
        World& w = *p.w;
        const int nodes = w.model_.node_count();
        for (int c = 0; c < energy_chunks(nodes); ++c) {
          if (w.monitor_->node_chunk_thread(c) != t) continue;
          const int begin = c * kEnergyChunk;
          const int cols = std::min(nodes, begin + kEnergyChunk) - begin;
          for (int i = 0; i < p.count; ++i) {
            copy_streaming((w.snapshot_.*p.arrays[i]).data() + 3 * begin,
                           (w.d_.state.*p.arrays[i]).data() + 3 * begin, 3 * std::size_t(cols));
          }
        }
        stream_fence();  // before the team's barrier publishes the copy
      },
      &copy);
}

void World::roll_back() {
  d_.state = snapshot_;
  reset_energy_reference();
}

void World::reset_energy_reference() {
  BlowUpMonitor::reset(model_, active_, d_.state, &d_.monitor);
}

World::EnergySums World::check_energy_sums(bool total) {
  return monitor_->sums(model_, active_, d_.state, *integrator_, total);
}

std::string World::check_energy(bool total) {
  return monitor_->check(model_, active_, d_.state, scratch_.fixed_nodes, *integrator_, total,
                        &d_.monitor);
}

bool World::step() {
  return finish_step(integrator_->step(model_, active_, step_params(), d_.state, scratch_));
}

bool World::finish_step(bool finite) {
  // Only what the scene declares: no pass at all without obstacles or tear strains.
  const bool contact = !model_.obstacles.empty() || model_.settings.contact.active();
  if (contact) contact_nodes_.clear();
  const auto per_displacement = [this] {
    return contact_force_per_displacement(integrator_->type(), d_.environment_damping_per_s,
                                          d_.time_step_s);
  };
  if (finite && !model_.obstacles.empty()) {
    apply_obstacle_contact(model_, d_.obstacle_poses, scratch_.fixed, live_triangles_,
                           per_displacement(), d_.time_step_s, &d_.state, &contact_loads_,
                           &contact_nodes_, &surface_contact_);
  }
  if (finite && model_.settings.contact.active()) {
    apply_body_contact(model_, live_triangles_, scratch_.fixed, per_displacement(), &d_.state,
                       &body_contact_, &body_loads_, &contact_nodes_);
  }
  if (contact) sort_contact_nodes(&contact_nodes_);
  if (finite && model_.has_tearing) check_tearing();
  std::string reason;
  if (!finite) {
    reason = "non-finite position";
  } else if (d_.state.step % kCheckEvery == 0) {
    // A snapshot only of a state that passed every test, so a roll-back never lands on a
    // state whose energy had not been checked.
    const bool total = d_.state.step % (kCheckEvery * kTotalEnergyEvery) == 0;
    reason = check_energy(total);
    if (reason.empty() && d_.monitor.growth_checks == 0 && total) {
      take_snapshot();
      instability_.unstable = false;
    }
  }
  if (reason.empty()) return true;
  report_instability(reason);
  return false;
}

bool World::check_stability() {
  const std::string reason = d_.state.x.allFinite() ? check_energy() : "non-finite position";
  if (reason.empty()) return true;
  report_instability(reason);
  return false;
}

void World::report_instability(const std::string& reason) {
  ++d_.monitor.instability_events;
  instability_.unstable = true;
  instability_.step = d_.state.step;
  instability_.time_s = d_.state.time_s;
  std::ostringstream m;
  m << reason << " at step " << d_.state.step << " (t = " << d_.state.time_s
    << " s, dt = " << d_.time_step_s << " s, dt_cr = " << d_.stability.critical_time_step_s
    << " s); rolled back to step " << snapshot_.step;
  instability_.reason = m.str();
  roll_back();
}

int World::steps_to_check() const {
  return kCheckEvery - static_cast<int>(d_.state.step % kCheckEvery);
}

int World::step_n(int n) {
  // Nothing runs between two steps but the prescribed nodes unless the scene has contact
  // (obstacles or between bodies) or tearing: then the steps up to the next check are one batch of
  // the integrator, and the check follows its last step as it follows that step in step().
  const bool batches =
      model_.obstacles.empty() && !model_.has_tearing && !model_.settings.contact.active();
  int k = 0;
  while (k < n) {
    if (!batches) {
      if (!step()) return k;
      ++k;
      continue;
    }
    const int m = std::min(n - k, steps_to_check());
    const std::int64_t first = d_.state.step;
    const double t0 = d_.state.time_s;
    const StepParams params = step_params();
    const int good = integrator_->step_n(model_, active_, params, d_.state, scratch_, m);
    if (good < m) {
      // Step `good` + 1 of the batch was the first non-finite one: reported at that step and
      // time, as step() reports it, and rolled back. The fast path's team ran on to the end of
      // the batch; the time is summed step by step, as the steps sum it.
      if (d_.state.step != first + good + 1) {
        d_.state.step = first + good + 1;
        d_.state.time_s = t0;
        for (int j = 0; j <= good; ++j) d_.state.time_s += params.dt_s;
      }
      finish_step(false);
      return k + good;
    }
    k += m;
    if (!finish_step(true)) return k - 1;
  }
  return n;
}

// ---------------------------------------------------------------------------------------------
// Operations

Status World::resolve(const std::string& body, int node, int* global) const {
  const int b = model_.find_body(body);
  if (b < 0) return Status::error("unknown body '" + body + "'");
  const Body& bd = model_.bodies[b];
  if (node < 0 || node >= bd.node_count) {
    std::ostringstream m;
    m << "node index " << node << " out of range for body '" << body << "' (0.."
      << bd.node_count - 1 << ")";
    return Status::error(m.str());
  }
  *global = bd.first_node + node;
  return Status::success();
}

Status World::check_nodes(const std::string& body, const std::vector<int>& nodes, int* b) const {
  *b = model_.find_body(body);
  if (*b < 0) return Status::error("unknown body '" + body + "'");
  if (nodes.empty()) return Status::error("nodes: empty list");
  const int count = model_.bodies[static_cast<std::size_t>(*b)].node_count;
  if (nodes.size() > static_cast<std::size_t>(count)) {
    return Status::error("nodes: " + std::to_string(nodes.size()) + " given, more than the " +
                         std::to_string(count) + " nodes of body '" + body + "'");
  }
  for (int node : nodes) {
    int g = 0;
    Status s = resolve(body, node, &g);
    if (!s) return s;
    if (!d_.state.alive[g]) return Status::error(node_name(model_, *b, node) + " was cut");
  }
  return Status::success();
}

Status World::pin(const std::string& body, const std::vector<int>& nodes, bool pinned,
                  const std::vector<Eigen::Vector3d>& positions) {
  int b = 0;
  Status s = check_nodes(body, nodes, &b);
  if (!s) return s;
  if (!positions.empty()) {
    if (!pinned) return Status::error("positions: only allowed when pinning");
    if (Status st = check_points(positions, nodes.size(), "positions"); !st) return st;
  }
  bool flags_changed = false;
  for (std::size_t k = 0; k < nodes.size(); ++k) {
    const int g = model_.bodies[b].first_node + nodes[k];
    flags_changed = flags_changed || (d_.state.pinned[g] != 0) != pinned;
    if (pinned) {
      if (!d_.state.pinned[g] && !d_.state.grabbed[g]) d_.state.target.col(g) = d_.state.x.col(g);
      d_.state.pinned[g] = 1;
      if (!positions.empty()) d_.state.target.col(g) = positions[k];
    } else {
      d_.state.pinned[g] = 0;
    }
  }
  if (flags_changed) {
    rebuild_fixed_nodes();
    on_change();
  } else if (!positions.empty()) {
    // Pins moved, none added or removed: no topology change, no re-estimate (as a grab's moved
    // target; a drag of a pinned node in rviz moves its pin at the feedback's rate).
    for (std::size_t k = 0; k < nodes.size(); ++k)
      snapshot_.target.col(model_.bodies[b].first_node + nodes[k]) = positions[k];
  }
  // A moved pin does work at the next step: the energy reference is taken after it.
  if (!positions.empty()) d_.monitor.energy_reference_pending = true;
  return Status::success();
}

Status World::grab(const std::string& body, int node, const Eigen::Vector3d& target) {
  return grab(body, std::vector<int>{node}, std::vector<Eigen::Vector3d>{target});
}

Status World::grab(const std::string& body, const std::vector<int>& nodes,
                   const std::vector<Eigen::Vector3d>& targets) {
  int b = 0;
  Status s = check_nodes(body, nodes, &b);
  if (!s) return s;
  if (Status st = check_points(targets, nodes.size(), "targets", "target"); !st) return st;
  bool newly_grabbed = false;
  for (std::size_t k = 0; k < nodes.size(); ++k) {
    const int g = model_.bodies[b].first_node + nodes[k];
    d_.state.target.col(g) = targets[k];
    if (d_.state.grabbed[g]) {  // moving the target changes no topology: no re-estimate
      snapshot_.target.col(g) = targets[k];
    } else {
      d_.state.grabbed[g] = 1;
      newly_grabbed = true;
    }
  }
  if (newly_grabbed) {
    rebuild_fixed_nodes();
    on_change();
  }
  return Status::success();
}

Status World::release(const std::string& body, int node) {
  return release(body, std::vector<int>{node});
}

Status World::release(const std::string& body, const std::vector<int>& nodes) {
  int b = 0;
  Status s = check_nodes(body, nodes, &b);
  if (!s) return s;
  for (int node : nodes) {
    if (!d_.state.grabbed[model_.bodies[b].first_node + node])
      return Status::error(node_name(model_, b, node) + " is not grabbed");
  }
  for (int node : nodes) {
    const int g = model_.bodies[b].first_node + node;
    d_.state.grabbed[g] = 0;
    // A pinned node released stays pinned where it was let go.
    if (d_.state.pinned[g]) d_.state.target.col(g) = d_.state.x.col(g);
  }
  rebuild_fixed_nodes();
  on_change();
  return Status::success();
}

Status World::cut(const std::string& body, const std::vector<int>& nodes, int* springs_removed) {
  int b = 0;
  Status s = check_nodes(body, nodes, &b);
  if (!s) return s;
  for (int node : nodes) {
    const int g = model_.bodies[b].first_node + node;
    d_.state.alive[g] = 0;
    d_.state.pinned[g] = 0;
    d_.state.grabbed[g] = 0;
    d_.state.v.col(g).setZero();
  }
  int removed = 0;
  for (int k = 0; k < model_.springs.size(); ++k) {
    if (d_.state.spring_alive[k] &&
        (!d_.state.alive[model_.springs.i[k]] || !d_.state.alive[model_.springs.j[k]])) {
      d_.state.spring_alive[k] = 0;
      ++removed;
    }
  }
  remove_dead_triangles(model_, d_.state, &live_triangles_);
  if (springs_removed) *springs_removed = removed;
  rebuild_active_springs();
  rebuild_fixed_nodes();
  on_change();
  return Status::success();
}

Status World::check_spring_scale(const std::string& body, double stiffness_scale,
                                 double damping_scale) const {
  if (model_.find_body(body) < 0) return Status::error("unknown body '" + body + "'");
  return check_spring_scales(stiffness_scale, damping_scale);
}

Status World::set_spring_scale(const std::string& body, double stiffness_scale,
                               double damping_scale) {
  if (Status st = check_spring_scale(body, stiffness_scale, damping_scale); !st) return st;
  const auto b = static_cast<std::size_t>(model_.find_body(body));
  d_.stiffness_scale[b] = stiffness_scale;
  d_.damping_scale[b] = damping_scale;
  rebuild_active_springs();
  on_change();
  return Status::success();
}

Status World::set_environment_damping(double c_per_s) {
  if (Status st = check_environment_damping(c_per_s); !st) return st;
  d_.environment_damping_per_s = c_per_s;
  on_change();  // projective dynamics factorises with c
  return Status::success();
}

Status World::set_safety_factor(double factor) {
  if (Status st = check_safety_factor(factor); !st) return st;
  d_.safety_factor = factor;
  on_change();
  return Status::success();
}

// ---------------------------------------------------------------------------------------------
// Internal bookkeeping (never in the step loop)

void World::rebuild_active_springs() {
  active_.clear();
  active_index_.clear();
  for (std::size_t b = 0; b < model_.bodies.size(); ++b) {
    const Body& body = model_.bodies[b];
    for (int k = body.first_spring; k < body.first_spring + body.spring_count; ++k) {
      if (!d_.state.spring_alive[k]) continue;
      // Only what the step reads; family and tear length stay in the model (active_index_).
      active_.i.push_back(model_.springs.i[k]);
      active_.j.push_back(model_.springs.j[k]);
      active_.stiffness.push_back(model_.springs.stiffness[k] * d_.stiffness_scale[b]);
      active_.damping.push_back(model_.springs.damping[k] * d_.damping_scale[b]);
      active_.rest_length.push_back(model_.springs.rest_length[k]);
      active_index_.push_back(k);
    }
  }
  spring_damping_ = false;  // no damping term in the force pass unless some spring has one
  for (double d : active_.damping) spring_damping_ = spring_damping_ || d > 0.0;
  // The gather pass of the step follows the active springs.
  build_incidence(active_, model_.node_count(), &scratch_.incidence);
}

void World::rebuild_fixed_nodes() {
  scratch_.fixed_nodes.clear();
  for (int n = 0; n < model_.node_count(); ++n) {
    scratch_.fixed[n] = !d_.state.alive[n] || d_.state.pinned[n] || d_.state.grabbed[n];
    if (scratch_.fixed[n]) scratch_.fixed_nodes.push_back(n);
  }
}

// ---------------------------------------------------------------------------------------------
// Views

Diagnostics World::diagnostics() const {
  Diagnostics d;
  d.time_s = d_.state.time_s;
  d.steps = d_.state.step;
  const NodeEnergies e = node_energies(model_, d_.state);
  d.kinetic_energy_j = e.kinetic_j;
  d.gravitational_energy_j = e.gravitational_j;
  spring_energy_and_strain(active_, d_.state.x, &d.elastic_energy_j, &d.max_strain);
  for (int n = 0; n < model_.node_count(); ++n) {
    if (!d_.state.alive[n]) continue;
    ++d.live_nodes;
    if (d_.state.pinned[n]) ++d.pinned_nodes;
    if (d_.state.grabbed[n]) ++d.grabbed_nodes;
  }
  d.live_springs = active_.size();
  d.instability_events = d_.monitor.instability_events;
  d.time_step_s = d_.time_step_s;
  d.critical_time_step_s = d_.stability.critical_time_step_s;
  return d;
}

Eigen::Vector3d World::body_center_of_mass(int b) const {
  const Body& body = model_.bodies[b];
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  double m = 0.0;
  for (int n = body.first_node; n < body.first_node + body.node_count; ++n) {
    if (!d_.state.alive[n]) continue;
    sum += model_.mass[n] * d_.state.x.col(n);
    m += model_.mass[n];
  }
  if (m > 0.0) return sum / m;
  // Every node was cut: the centroid of where they were, still finite.
  return d_.state.x.middleCols(body.first_node, body.node_count).rowwise().mean();
}

bool World::nearest_node(const Eigen::Vector3d& point, int* body, int* node,
                         double* distance) const {
  if (!point.allFinite()) return false;
  double best = std::numeric_limits<double>::infinity();
  int best_g = -1;
  for (int n = 0; n < model_.node_count(); ++n) {
    if (!d_.state.alive[n]) continue;
    const double d2 = (d_.state.x.col(n) - point).squaredNorm();
    if (d2 < best) {
      best = d2;
      best_g = n;
    }
  }
  if (best_g < 0) return false;
  for (std::size_t b = 0; b < model_.bodies.size(); ++b) {
    const Body& bd = model_.bodies[b];
    if (best_g >= bd.first_node && best_g < bd.first_node + bd.node_count) {
      *body = static_cast<int>(b);
      *node = best_g - bd.first_node;
      *distance = std::sqrt(best);
      return true;
    }
  }
  return false;
}

}  // namespace mass_spring_sim

namespace mass_spring_sim {

// ---------------------------------------------------------------------------------------------
// Tearing, tool contact, reactions, hash

void World::check_tearing() {
  if (!tear_overstretched(model_, active_, active_index_, &d_.state, &torn_)) return;
  rebuild_active_springs();
  remove_dead_triangles(model_, d_.state, &live_triangles_);
  on_change();  // fewer springs: the critical step is re-estimated
}

std::vector<int> World::take_torn_springs() {
  std::vector<int> out;
  out.swap(torn_);
  return out;
}

Status World::set_obstacle_pose(const std::string& name, const Pose3d& pose) {
  for (std::size_t k = 0; k < model_.obstacles.size(); ++k) {
    if (model_.obstacles[k].name != name) continue;
    if (!pose.matrix().allFinite())
      return Status::error("pose of obstacle '" + name + "': not finite");
    if (Status st = check_position(pose.translation(), "pose of obstacle '" + name + "'"); !st)
      return st;
    // A tool that moves does work on the body it pushes (like a moved pin): the energy bound of
    // the blow-up check is taken again from the state after the move, not kept from before it.
    if (pose.matrix() != d_.obstacle_poses[k].matrix()) d_.monitor.energy_reference_pending = true;
    d_.obstacle_poses[k] = pose;
    return Status::success();
  }
  return Status::error("unknown obstacle '" + name + "'");
}

ContactLoad World::contact_load(int body, int obstacle) const {
  const std::size_t k = static_cast<std::size_t>(body) * model_.obstacles.size() +
                        static_cast<std::size_t>(obstacle);
  return k < contact_loads_.size() ? contact_loads_[k] : ContactLoad{};
}

ContactLoad World::body_load(int from, int to) const {
  const int bodies = static_cast<int>(model_.bodies.size());
  if (from < 0 || to < 0 || from >= bodies || to >= bodies) return ContactLoad{};
  const auto k = static_cast<std::size_t>(from * bodies + to);
  return k < body_loads_.size() ? body_loads_[k] : ContactLoad{};
}

Status World::group_load(const std::string& body, const std::vector<int>& nodes,
                         Eigen::Vector3d* force, Eigen::Vector3d* moment,
                         Eigen::Vector3d* centroid) const {
  int b = 0;
  Status s = check_nodes(body, nodes, &b);
  if (!s) return s;
  std::vector<int> group;
  for (int node : nodes) group.push_back(model_.bodies[b].first_node + node);
  std::sort(group.begin(), group.end());
  group.erase(std::unique(group.begin(), group.end()), group.end());
  const GroupLoad load = mass_spring_sim::group_load(model_, active_, scratch_.incidence, d_.state,
                                                     group);
  *force = load.force;
  if (moment) *moment = load.moment;
  if (centroid) *centroid = load.centroid;
  return Status::success();
}

std::uint64_t World::state_hash() const {
  WordHash h;
  h.matrix(d_.state.x);
  h.matrix(d_.state.x_prev);
  h.matrix(d_.state.v);
  h.matrix(d_.state.target);
  h.array(d_.state.pinned);
  h.array(d_.state.alive);
  h.array(d_.state.grabbed);
  h.array(d_.state.spring_alive);
  h.value(d_.state.time_s);
  h.value(d_.state.step);
  for (const Pose3d& pose : d_.obstacle_poses) h.bytes(pose.data(), 16 * sizeof(double));
  return h.get();
}

}  // namespace mass_spring_sim
