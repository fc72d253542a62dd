#include "mass_spring_sim/core/world.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <sstream>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "mass_spring_sim/core/forces.h"
#include "mass_spring_sim/core/hash.h"

namespace mass_spring_sim {

namespace {

// Blow-up detection runs every kCheckEvery steps (a kinetic-energy pass over the nodes, on the
// threads of the last step: a 128^2 cloth, 19-27 us against 60-130 us a step, measured with a
// scratch driver on 1 and 2 threads, so under 1 % of the stepping). Two signs of an explicit
// scheme past its stability limit:
// - growth rate: the kinetic energy grows more than kGrowthFactor times in each of
//   kGrowthChecks consecutive checks (64x in 96 steps). A passive system driven by gravity grows
//   at most polynomially and never trips it.
// - energy from nowhere: with no node prescribed, the total energy (kinetic + elastic +
//   gravitational) may only oscillate about its value after the last operation; a gain larger
//   than kEnergyGainFactor times the reference scale (the measured kinetic energy of a mode near
//   the limit is up to 4x off, so the margin is wide) (kinetic + elastic + m |g| L, L the size of
//   the body) is blow-up, even when the geometric nonlinearity saturates the growth.
constexpr int kCheckEvery = 32;
// The energy-from-nowhere bound needs the elastic energy, a pass over every spring that costs
// about a step and a half (a 128^2 cloth: 115 us on 2 threads, 190 us on one), and a state that
// passes it is copied as the snapshot (60-95 us). Only every kTotalEnergyEvery-th check (every
// 128 steps) evaluates it: a gain that is slow is not urgent, and a fast one trips the growth
// rate, which every check still tests.
constexpr int kTotalEnergyEvery = 4;
constexpr int kGrowthChecks = 3;
constexpr double kGrowthFactor = 4.0;
constexpr double kEnergyGainFactor = 10.0;
// Below this kinetic energy [J] growth is not judged (a body starting from rest).
constexpr double kEnergyFloorJ = 1e-9;

std::string node_name(const Model& model, int b, int node) {
  std::ostringstream s;
  s << "node " << node << " of body '" << model.bodies[b].name << "'";
  return s.str();
}

// Energies of the live nodes of chunk `chunk` (forces.h, kEnergyChunk): kinetic 1/2 m |v|^2 and
// gravitational -m g . x [J], node n in partial sum n % kEnergyLanes, the partial sums added in
// order (independent additions, as spring energies). One compiled body for the check and
// diagnostics (noinline, both sums always): a variant with the kinetic sum alone was compiled
// to other bits (GCC forms FMAs per loop body), and the check must have diagnostics' bits.
struct NodeEnergies {
  double kinetic_j = 0.0, gravitational_j = 0.0;
};
[[gnu::noinline]] NodeEnergies node_energies_chunk(const Model& model, const State& state,
                                                   int chunk) {
  const int begin = chunk * kEnergyChunk;
  const int end = std::min(model.node_count(), begin + kEnergyChunk);
  const double gx = model.settings.gravity_m_per_s2.x(), gy = model.settings.gravity_m_per_s2.y(),
               gz = model.settings.gravity_m_per_s2.z();
  const double* __restrict m = model.mass.data();
  const std::uint8_t* __restrict alive = state.alive.data();
  const double* __restrict X = state.x.data();
  const double* __restrict V = state.v.data();
  double kinetic[kEnergyLanes] = {0.0}, gravitational[kEnergyLanes] = {0.0};
  const auto lane = [&](int n, int k) {
    const double* v = V + 3 * n;
    const double* p = X + 3 * n;
    // A weight, not a branch (which kept GCC from vectorising): a cut node's mass counts 0, and
    // its motion is finite (held where it was cut), so it adds exact zeros.
    const double mass = alive[n] ? m[n] : 0.0;
    kinetic[k] += 0.5 * mass * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    gravitational[k] -= mass * (gx * p[0] + gy * p[1] + gz * p[2]);
  };
  int n = begin;
  for (; n + kEnergyLanes <= end; n += kEnergyLanes) {
    for (int k = 0; k < kEnergyLanes; ++k) lane(n + k, k);
  }
  for (int k = 0; n < end; ++n, ++k) lane(n, k);
  NodeEnergies e;
  for (int k = 0; k < kEnergyLanes; ++k) {
    e.kinetic_j += kinetic[k];
    e.gravitational_j += gravitational[k];
  }
  return e;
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

// The chunks' sums in chunk order (diagnostics() and the energy reference).
NodeEnergies node_energies(const Model& model, const State& state) {
  NodeEnergies e;
  for (int c = 0; c < energy_chunks(model.node_count()); ++c) {
    const NodeEnergies chunk = node_energies_chunk(model, state, c);
    e.kinetic_j += chunk.kinetic_j;
    e.gravitational_j += chunk.gravitational_j;
  }
  return e;
}

}  // namespace

World::World(Model model)
    : model_(std::move(model)), integrator_(make_integrator(model_.settings.integrator)) {
  projective_iterations_ = model_.settings.projective_iterations;
  threads_ = model_.settings.threads;
  fast_path_enabled_ = model_.settings.fast_path;
  stiffness_scale_.assign(model_.bodies.size(), 1.0);
  damping_scale_.assign(model_.bodies.size(), 1.0);
  environment_damping_per_s_ = model_.settings.environment_damping_per_s;
  safety_factor_ = model_.settings.safety_factor;
  dt_auto_ = model_.settings.time_step_auto;
  dt_s_ = dt_auto_ ? model_.settings.max_time_step_s : model_.settings.time_step_s;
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
  // One slot per chunk of the check's passes, for the most springs there can be (no allocation
  // when springs are cut).
  chunk_kinetic_j_.assign(energy_chunks(n), 0.0);
  chunk_gravitational_j_.assign(energy_chunks(n), 0.0);
  node_chunk_thread_.assign(energy_chunks(n), 0);
  chunk_elastic_j_.assign(energy_chunks(model_.spring_count()), 0.0);
  spring_chunk_thread_.assign(energy_chunks(model_.spring_count()), 0);
  reset();
}

void World::reset() {
  const int n = model_.node_count();
  state_.x = model_.initial_positions;
  state_.v = model_.initial_velocities;
  state_.x_prev = state_.x;
  state_.target = state_.x;
  state_.time_s = 0.0;
  state_.step = 0;
  state_.pinned = model_.initially_pinned;
  state_.alive.assign(n, 1);
  state_.grabbed.assign(n, 0);
  state_.spring_alive.assign(model_.springs.size(), 1);
  for (int i = 0; i < n; ++i) {
    if (state_.pinned[i]) state_.v.col(i).setZero();
  }
  live_triangles_.clear();
  for (std::size_t t = 0; t < model_.triangles.size(); ++t) {
    live_triangles_.push_back(static_cast<int>(t));
  }
  instability_ = InstabilityReport{};
  instability_events_ = 0;
  recovery_scale_ = 1.0;
  torn_.clear();
  obstacle_pose_.assign(model_.obstacles.size(), Eigen::Isometry3d::Identity());
  dt_auto_ = model_.settings.time_step_auto;
  if (!dt_auto_) dt_s_ = model_.settings.time_step_s;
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
  p.dt_s = dt_s_;
  p.environment_damping_per_s = environment_damping_per_s_;
  p.gravity_m_per_s2 = model_.settings.gravity_m_per_s2;
  p.projective_iterations = projective_iterations_;
  p.vbd_iterations = model_.settings.vbd_iterations;
  p.vbd_multigrid = model_.settings.vbd_multigrid;
  p.threads = threads_;
  p.spring_damping = spring_damping_;  // cached with the active springs
  p.fast_path = fast_path_enabled_;
  return p;
}

double World::auto_time_step_s() const {
  return recovery_scale_ * std::min(safety_factor_ * stability_.critical_time_step_s,
                                    model_.settings.max_time_step_s);
}

std::string World::recover() {
  const double old_dt = dt_s_;
  recovery_scale_ = std::max(recovery_scale_ * 0.5, 1.0 / 64.0);
  dt_auto_ = true;
  on_change();
  if (dt_s_ >= old_dt) {  // the re-estimate alone did not shrink the step: force it
    dt_s_ = 0.5 * old_dt;
    restart_scheme();
    take_snapshot();
  }
  std::ostringstream m;
  m << "recovered: time step " << old_dt << " s -> " << dt_s_ << " s (critical "
    << stability_.critical_time_step_s << " s)";
  return m.str();
}

void World::on_change() {
  stability_ = estimate_critical_time_step(active_, model_.mass, scratch_.fixed, state_.x,
                                           model_.settings.time_step_bound);
  // The integrator's own limit (central difference: Eq. 9 with the damping correction).
  const double omega = stability_.omega_max_rad_per_s;
  if (omega > 0.0 && integrator_->explicit_environment_damping()) {
    stability_.damping_ratio += environment_damping_per_s_ / (2.0 * omega);
  }
  stability_.critical_time_step_s =
      omega > 0.0 ? integrator_->stable_omega_dt(stability_.damping_ratio) / omega
                  : std::numeric_limits<double>::infinity();
  if (dt_auto_ && auto_time_step_s() != dt_s_) {
    dt_s_ = auto_time_step_s();
    restart_scheme();
  } else {
    integrator_->prepare(model_, active_, step_params(), state_, scratch_);
  }
  reset_energy_reference();
  // Roll-back must never undo an operation: the last good state is the one just changed.
  take_snapshot();
}

void World::restart_scheme() {
  const StepParams params = step_params();
  integrator_->prepare(model_, active_, params, state_, scratch_);
  integrator_->restart(model_, active_, params, state_, scratch_);
}

void World::set_integrator(IntegratorType type) {
  integrator_ = make_integrator(type);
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
  integrator_->prepare(model_, active_, step_params(), state_, scratch_);
  return Status::success();
}

void World::set_fast_path(bool enabled) {
  fast_path_enabled_ = enabled;
  integrator_->prepare(model_, active_, step_params(), state_, scratch_);
}

Status World::set_projective_iterations(int iterations) {
  if (Status st = check_projective_iterations(iterations); !st) return st;
  projective_iterations_ = iterations;
  return Status::success();
}

Status World::set_time_step(double dt_s, std::string* warning) {
  if (Status st = check_time_step(dt_s); !st) return st;
  dt_auto_ = false;
  if (warning) {
    warning->clear();
    if (dt_s > stability_.critical_time_step_s) {
      std::ostringstream m;
      m << "time step " << dt_s << " s is above the estimated critical time step "
        << stability_.critical_time_step_s << " s: the scheme may be unstable";
      *warning = m.str();
    }
  }
  if (dt_s != dt_s_) {
    dt_s_ = dt_s;
    restart_scheme();
    take_snapshot();
  }
  return Status::success();
}

void World::set_time_step_auto() {
  dt_auto_ = true;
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

void World::assign_chunk_threads(bool springs) {
  for (int c = 0; c < energy_chunks(model_.node_count()); ++c) {
    node_chunk_thread_[c] = integrator_->node_thread(c * kEnergyChunk);
  }
  if (!springs) return;
  for (int c = 0; c < energy_chunks(active_.size()); ++c) {
    spring_chunk_thread_[c] = integrator_->node_thread(active_.i[c * kEnergyChunk]);
  }
}

void World::take_snapshot() {
  // The 3 x N arrays are copied by node chunks on the threads of the last step, each chunk by
  // the thread whose cache holds it: one thread reading them all moved every cache line across
  // the cores, a few hundred microseconds at 128^2. Everything else by assignment, so that no
  // field of State is ever left out: the big arrays are swapped out of both states first (a
  // swap of Eigen's buffers, no allocation), then swapped back.
  Eigen::Matrix3Xd State::*const kArrays[] = {&State::x, &State::x_prev, &State::v,
                                              &State::target};
  constexpr int kCount = sizeof(kArrays) / sizeof(kArrays[0]);
  for (auto a : kArrays) {
    if ((snapshot_.*a).cols() != (state_.*a).cols()) {  // the first snapshot of the world
      snapshot_ = state_;
      return;
    }
  }
  Eigen::Matrix3Xd held[kCount][2];  // empty: no allocation
  for (int i = 0; i < kCount; ++i) {
    held[i][0].swap(state_.*kArrays[i]);
    held[i][1].swap(snapshot_.*kArrays[i]);
  }
  snapshot_ = state_;
  for (int i = 0; i < kCount; ++i) {
    (state_.*kArrays[i]).swap(held[i][0]);
    (snapshot_.*kArrays[i]).swap(held[i][1]);
  }
  assign_chunk_threads(false);
  struct Copy {
    World* w;
    Eigen::Matrix3Xd State::*const* arrays;
    int count;
  } copy{this, kArrays, kCount};
  integrator_->run_on_team(
      [](void* context, int t) {
        const Copy& p = *static_cast<const Copy*>(context);
        World& w = *p.w;
        const int nodes = w.model_.node_count();
        for (int c = 0; c < energy_chunks(nodes); ++c) {
          if (w.node_chunk_thread_[c] != t) continue;
          const int begin = c * kEnergyChunk;
          const int cols = std::min(nodes, begin + kEnergyChunk) - begin;
          for (int i = 0; i < p.count; ++i) {
            copy_streaming((w.snapshot_.*p.arrays[i]).data() + 3 * begin,
                           (w.state_.*p.arrays[i]).data() + 3 * begin, 3 * std::size_t(cols));
          }
        }
        stream_fence();  // before the team's barrier publishes the copy
      },
      &copy);
}

void World::roll_back() {
  state_ = snapshot_;
  reset_energy_reference();
}

void World::reset_energy_reference() {
  growth_checks_ = 0;
  last_check_energy_j_ = node_energies(model_, state_).kinetic_j;
  take_energy_reference();
}

void World::take_energy_reference() {
  const Diagnostics d = diagnostics();
  energy_reference_pending_ = false;
  reference_energy_j_ = d.total_energy_j();
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  double mass = 0.0;
  for (int n = 0; n < model_.node_count(); ++n) {
    if (!state_.alive[n]) continue;
    lo = lo.cwiseMin(state_.x.col(n));
    hi = hi.cwiseMax(state_.x.col(n));
    mass += model_.mass[n];
  }
  const double size = mass > 0.0 ? (hi - lo).norm() : 0.0;
  reference_scale_j_ = d.kinetic_energy_j + d.elastic_energy_j +
                       mass * model_.settings.gravity_m_per_s2.norm() * size + kEnergyFloorJ;
}

World::EnergySums World::check_energy_sums(bool total) {
  // Each chunk on the thread whose cache holds its nodes (springs: their first spring's node i),
  // the chunks' sums added here in chunk order: the bits of diagnostics() on any thread count.
  assign_chunk_threads(total);
  struct Pass {
    World* w;
    bool total;
  } pass{this, total};
  integrator_->run_on_team(
      [](void* context, int t) {
        const Pass& p = *static_cast<const Pass*>(context);
        World& w = *p.w;
        for (int c = 0; c < energy_chunks(w.model_.node_count()); ++c) {
          if (w.node_chunk_thread_[c] != t) continue;
          const NodeEnergies e = node_energies_chunk(w.model_, w.state_, c);
          w.chunk_kinetic_j_[c] = e.kinetic_j;
          w.chunk_gravitational_j_[c] = e.gravitational_j;
        }
        if (!p.total) return;
        for (int c = 0; c < energy_chunks(w.active_.size()); ++c) {
          if (w.spring_chunk_thread_[c] != t) continue;
          w.chunk_elastic_j_[c] = spring_elastic_energy_chunk(w.active_, w.state_.x, c);
        }
      },
      &pass);
  EnergySums e;
  for (int c = 0; c < energy_chunks(model_.node_count()); ++c) {
    e.kinetic_j += chunk_kinetic_j_[c];
    e.gravitational_j += chunk_gravitational_j_[c];
  }
  if (total) {
    for (int c = 0; c < energy_chunks(active_.size()); ++c) e.elastic_j += chunk_elastic_j_[c];
  }
  return e;
}

std::string World::check_energy(bool total) {
  const EnergySums sums = check_energy_sums(total);
  const double ke = sums.kinetic_j;
  if (last_check_energy_j_ > kEnergyFloorJ && ke > kGrowthFactor * last_check_energy_j_) {
    ++growth_checks_;
  } else {
    growth_checks_ = 0;
  }
  last_check_energy_j_ = ke;
  if (growth_checks_ >= kGrowthChecks) {
    std::ostringstream m;
    m << "energy growth: kinetic energy rose more than " << kGrowthFactor << "x in each of "
      << kGrowthChecks << " checks " << kCheckEvery << " steps apart (now " << ke << " J)";
    return m.str();
  }
  for (int n : scratch_.fixed_nodes) {
    // Work done by a grabbed node is real: no energy bound while one is grabbed.
    if (state_.grabbed[n]) return {};
  }
  if (energy_reference_pending_) {
    take_energy_reference();
    return {};
  }
  if (!total) return {};
  // Diagnostics::total_energy_j() of the state, bit for bit: kinetic + (elastic + gravitational).
  const double gain = (ke + (sums.elastic_j + sums.gravitational_j)) - reference_energy_j_;
  if (gain > kEnergyGainFactor * reference_scale_j_) {
    std::ostringstream m;
    m << "energy growth: total energy rose by " << gain << " J with nothing doing work (reference "
      << reference_energy_j_ << " J, scale " << reference_scale_j_ << " J)";
    return m.str();
  }
  return {};
}

bool World::step() {
  return finish_step(integrator_->step(model_, active_, step_params(), state_, scratch_));
}

bool World::finish_step(bool finite) {
  // Only what the scene declares: no pass at all without obstacles or tear strains.
  if (finite && !model_.obstacles.empty()) apply_contact();
  if (finite && model_.has_tearing) check_tearing();
  std::string reason;
  if (!finite) {
    reason = "non-finite position";
  } else if (state_.step % kCheckEvery == 0) {
    // A snapshot only of a state that passed every test, so a roll-back never lands on a
    // state whose energy had not been checked.
    const bool total = state_.step % (kCheckEvery * kTotalEnergyEvery) == 0;
    reason = check_energy(total);
    if (reason.empty() && growth_checks_ == 0 && total) {
      take_snapshot();
      instability_.unstable = false;
    }
  }
  if (reason.empty()) return true;
  report_instability(reason);
  return false;
}

bool World::check_stability() {
  const std::string reason = state_.x.allFinite() ? check_energy() : "non-finite position";
  if (reason.empty()) return true;
  report_instability(reason);
  return false;
}

void World::report_instability(const std::string& reason) {
  ++instability_events_;
  instability_.unstable = true;
  instability_.step = state_.step;
  instability_.time_s = state_.time_s;
  std::ostringstream m;
  m << reason << " at step " << state_.step << " (t = " << state_.time_s << " s, dt = " << dt_s_
    << " s, dt_cr = " << stability_.critical_time_step_s << " s); rolled back to step "
    << snapshot_.step;
  instability_.reason = m.str();
  roll_back();
}

int World::steps_to_check() const {
  return kCheckEvery - static_cast<int>(state_.step % kCheckEvery);
}

int World::step_n(int n) {
  // Nothing runs between two steps but the prescribed nodes unless the scene has contact or
  // tearing: then the steps up to the next check are one batch of the integrator, and the
  // check follows its last step as it follows that step in step().
  const bool batches = model_.obstacles.empty() && !model_.has_tearing;
  int k = 0;
  while (k < n) {
    if (!batches) {
      if (!step()) return k;
      ++k;
      continue;
    }
    const int m = std::min(n - k, steps_to_check());
    const std::int64_t first = state_.step;
    const double t0 = state_.time_s;
    const StepParams params = step_params();
    const int good = integrator_->step_n(model_, active_, params, state_, scratch_, m);
    if (good < m) {
      // Step `good` + 1 of the batch was the first non-finite one: reported at that step and
      // time, as step() reports it, and rolled back. The fast path's team ran on to the end of
      // the batch; the time is summed step by step, as the steps sum it.
      if (state_.step != first + good + 1) {
        state_.step = first + good + 1;
        state_.time_s = t0;
        for (int j = 0; j <= good; ++j) state_.time_s += params.dt_s;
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
    if (!state_.alive[g]) return Status::error(node_name(model_, *b, node) + " was cut");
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
    if (positions.size() != nodes.size()) {
      std::ostringstream m;
      m << "positions: " << positions.size() << " given for " << nodes.size() << " nodes";
      return Status::error(m.str());
    }
    for (std::size_t k = 0; k < positions.size(); ++k) {
      Status st = check_position(positions[k], "positions[" + std::to_string(k) + "]");
      if (!st) return st;
    }
  }
  for (std::size_t k = 0; k < nodes.size(); ++k) {
    const int g = model_.bodies[b].first_node + nodes[k];
    if (pinned) {
      if (!state_.pinned[g] && !state_.grabbed[g]) state_.target.col(g) = state_.x.col(g);
      state_.pinned[g] = 1;
      if (!positions.empty()) state_.target.col(g) = positions[k];
    } else {
      state_.pinned[g] = 0;
    }
  }
  rebuild_fixed_nodes();
  on_change();
  // A moved pin does work at the next step: the energy reference is taken after it.
  if (!positions.empty()) energy_reference_pending_ = true;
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
  if (targets.size() != nodes.size()) {
    std::ostringstream m;
    m << "targets: " << targets.size() << " given for " << nodes.size() << " nodes";
    return Status::error(m.str());
  }
  for (std::size_t k = 0; k < targets.size(); ++k) {
    const std::string field =
        nodes.size() == 1 ? std::string("target") : "targets[" + std::to_string(k) + "]";
    if (Status st = check_position(targets[k], field); !st) return st;
  }
  bool newly_grabbed = false;
  for (std::size_t k = 0; k < nodes.size(); ++k) {
    const int g = model_.bodies[b].first_node + nodes[k];
    state_.target.col(g) = targets[k];
    if (state_.grabbed[g]) {  // moving the target changes no topology: no re-estimate
      snapshot_.target.col(g) = targets[k];
    } else {
      state_.grabbed[g] = 1;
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
    if (!state_.grabbed[model_.bodies[b].first_node + node])
      return Status::error(node_name(model_, b, node) + " is not grabbed");
  }
  for (int node : nodes) {
    const int g = model_.bodies[b].first_node + node;
    state_.grabbed[g] = 0;
    // A pinned node released stays pinned where it was let go.
    if (state_.pinned[g]) state_.target.col(g) = state_.x.col(g);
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
    state_.alive[g] = 0;
    state_.pinned[g] = 0;
    state_.grabbed[g] = 0;
    state_.v.col(g).setZero();
  }
  int removed = 0;
  for (int k = 0; k < model_.springs.size(); ++k) {
    if (state_.spring_alive[k] &&
        (!state_.alive[model_.springs.i[k]] || !state_.alive[model_.springs.j[k]])) {
      state_.spring_alive[k] = 0;
      ++removed;
    }
  }
  remove_dead_triangles();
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
  stiffness_scale_[b] = stiffness_scale;
  damping_scale_[b] = damping_scale;
  rebuild_active_springs();
  on_change();
  return Status::success();
}

Status World::set_environment_damping(double c_per_s) {
  if (Status st = check_environment_damping(c_per_s); !st) return st;
  environment_damping_per_s_ = c_per_s;
  on_change();  // projective dynamics factorises with c
  return Status::success();
}

Status World::set_safety_factor(double factor) {
  if (Status st = check_safety_factor(factor); !st) return st;
  safety_factor_ = factor;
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
      if (!state_.spring_alive[k]) continue;
      // Only what the step reads; family and tear length stay in the model (active_index_).
      active_.i.push_back(model_.springs.i[k]);
      active_.j.push_back(model_.springs.j[k]);
      active_.stiffness.push_back(model_.springs.stiffness[k] * stiffness_scale_[b]);
      active_.damping.push_back(model_.springs.damping[k] * damping_scale_[b]);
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
    scratch_.fixed[n] = !state_.alive[n] || state_.pinned[n] || state_.grabbed[n];
    if (scratch_.fixed[n]) scratch_.fixed_nodes.push_back(n);
  }
}

// ---------------------------------------------------------------------------------------------
// Views

Diagnostics World::diagnostics() const {
  Diagnostics d;
  d.time_s = state_.time_s;
  d.steps = state_.step;
  const NodeEnergies e = node_energies(model_, state_);
  d.kinetic_energy_j = e.kinetic_j;
  d.gravitational_energy_j = e.gravitational_j;
  spring_energy_and_strain(active_, state_.x, &d.elastic_energy_j, &d.max_strain);
  for (int n = 0; n < model_.node_count(); ++n) {
    if (!state_.alive[n]) continue;
    ++d.live_nodes;
    if (state_.pinned[n]) ++d.pinned_nodes;
    if (state_.grabbed[n]) ++d.grabbed_nodes;
  }
  d.live_springs = active_.size();
  d.instability_events = instability_events_;
  d.time_step_s = dt_s_;
  d.critical_time_step_s = stability_.critical_time_step_s;
  return d;
}

Eigen::Vector3d World::body_center_of_mass(int b) const {
  const Body& body = model_.bodies[b];
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  double m = 0.0;
  for (int n = body.first_node; n < body.first_node + body.node_count; ++n) {
    if (!state_.alive[n]) continue;
    sum += model_.mass[n] * state_.x.col(n);
    m += model_.mass[n];
  }
  if (m > 0.0) return sum / m;
  // Every node was cut: the centroid of where they were, still finite.
  return state_.x.middleCols(body.first_node, body.node_count).rowwise().mean();
}

bool World::nearest_node(const Eigen::Vector3d& point, int* body, int* node,
                         double* distance) const {
  if (!point.allFinite()) return false;
  double best = std::numeric_limits<double>::infinity();
  int best_g = -1;
  for (int n = 0; n < model_.node_count(); ++n) {
    if (!state_.alive[n]) continue;
    const double d2 = (state_.x.col(n) - point).squaredNorm();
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

void World::remove_dead_triangles() {
  // A triangle lives while its three nodes do and no spring along one of its edges was torn.
  std::vector<std::pair<int, int>> torn_edges;
  for (std::size_t k = 0; k < state_.spring_alive.size(); ++k) {
    const int a = model_.springs.i[k], b = model_.springs.j[k];
    if (!state_.spring_alive[k] && state_.alive[a] && state_.alive[b]) {
      torn_edges.emplace_back(std::min(a, b), std::max(a, b));
    }
  }
  std::sort(torn_edges.begin(), torn_edges.end());
  auto torn = [&](int a, int b) {
    return std::binary_search(torn_edges.begin(), torn_edges.end(),
                              std::make_pair(std::min(a, b), std::max(a, b)));
  };
  live_triangles_.erase(
      std::remove_if(live_triangles_.begin(), live_triangles_.end(),
                     [&](int t) {
                       const auto& tri = model_.triangles[t];
                       return !state_.alive[tri[0]] || !state_.alive[tri[1]] ||
                              !state_.alive[tri[2]] || torn(tri[0], tri[1]) ||
                              torn(tri[1], tri[2]) || torn(tri[2], tri[0]);
                     }),
      live_triangles_.end());
}

void World::check_tearing() {
  bool any = false;
  for (int s = 0; s < active_.size(); ++s) {
    const double l = (state_.x.col(active_.i[s]) - state_.x.col(active_.j[s])).norm();
    if (l > model_.springs.tear_length[active_index_[s]]) {
      state_.spring_alive[active_index_[s]] = 0;
      torn_.push_back(active_index_[s]);
      any = true;
    }
  }
  if (!any) return;
  rebuild_active_springs();
  remove_dead_triangles();
  on_change();  // fewer springs: the critical step is re-estimated
}

std::vector<int> World::take_torn_springs() {
  std::vector<int> out;
  out.swap(torn_);
  return out;
}

Status World::set_obstacle_pose(const std::string& name, const Eigen::Isometry3d& pose) {
  for (std::size_t k = 0; k < model_.obstacles.size(); ++k) {
    if (model_.obstacles[k].name != name) continue;
    if (!pose.matrix().allFinite()) return Status::error("pose of obstacle '" + name + "': not finite");
    if (Status st = check_position(pose.translation(), "pose of obstacle '" + name + "'"); !st)
      return st;
    // A tool that moves does work on the body it pushes (like a moved pin): the energy bound of
    // the blow-up check is taken again from the state after the move, not kept from before it.
    if (pose.matrix() != obstacle_pose_[k].matrix()) energy_reference_pending_ = true;
    obstacle_pose_[k] = pose;
    return Status::success();
  }
  return Status::error("unknown obstacle '" + name + "'");
}

void World::apply_contact() {
  // Each free node found inside an obstacle is put back on its surface along the outward normal,
  // and its velocity into the obstacle is removed (inelastic, frictionless contact). Positions
  // are corrected every step, so the scheme's next step sees the node outside.
  for (std::size_t k = 0; k < model_.obstacles.size(); ++k) {
    const Obstacle& o = model_.obstacles[k];
    const Eigen::Isometry3d& pose = obstacle_pose_[k];
    const Eigen::Vector3d p0 = pose * o.point;
    const Eigen::Vector3d p1 = pose * o.end;
    const Eigen::Vector3d plane_n = pose.linear() * o.normal;
    for (int n = 0; n < model_.node_count(); ++n) {
      if (scratch_.fixed[n]) continue;
      const Eigen::Vector3d x = state_.x.col(n);
      Eigen::Vector3d normal;
      double depth = 0.0;  // > 0 inside
      if (o.type == ObstacleType::kPlane) {
        depth = -(x - p0).dot(plane_n);
        normal = plane_n;
      } else {
        Eigen::Vector3d c = p0;
        if (o.type == ObstacleType::kCapsule) {
          const Eigen::Vector3d ab = p1 - p0;
          const double len2 = ab.squaredNorm();
          const double t = len2 > 0.0 ? std::clamp((x - p0).dot(ab) / len2, 0.0, 1.0) : 0.0;
          c = p0 + t * ab;
        }
        const Eigen::Vector3d r = x - c;
        const double d = r.norm();
        depth = o.radius_m - d;
        normal = d > 1e-12 ? Eigen::Vector3d(r / d) : Eigen::Vector3d::UnitZ();
      }
      if (depth <= 0.0) continue;
      // The correction moves u_t and u_{t-dt} together, so that it adds no velocity (a
      // projection that did would inject energy through the lagged damping); then the
      // velocity into the obstacle is removed.
      state_.x.col(n) += depth * normal;
      state_.x_prev.col(n) += depth * normal;
      const double un = (state_.x.col(n) - state_.x_prev.col(n)).dot(normal);
      if (un < 0.0) state_.x_prev.col(n) += un * normal;
      const double vn = state_.v.col(n).dot(normal);
      if (vn < 0.0) state_.v.col(n) -= vn * normal;
    }
  }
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
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (int g : group) c += state_.x.col(g);
  c /= static_cast<double>(group.size());
  Eigen::Vector3d f = Eigen::Vector3d::Zero(), m = Eigen::Vector3d::Zero();
  const std::vector<int>& off = scratch_.incidence.offsets;
  for (int g : group) {
    // f_springs on node g (Eqs. 1-2 at the current positions and velocities) plus its weight.
    Eigen::Vector3d fg = model_.mass[g] * model_.settings.gravity_m_per_s2;
    for (int e = off[g]; e < off[g + 1]; ++e) {
      const int entry = scratch_.incidence.end[e];
      const int sp = SpringIncidence::spring(entry);
      const int i = active_.i[sp], j = active_.j[sp];
      const Eigen::Vector3d r = state_.x.col(i) - state_.x.col(j);
      const double l = r.norm();
      if (l < kMinSpringLength) continue;
      const Eigen::Vector3d dir = r / l;
      const double mag = active_.stiffness[sp] * (l - active_.rest_length[sp]) +
                         active_.damping[sp] * (state_.v.col(i) - state_.v.col(j)).dot(dir);
      fg += SpringIncidence::sign(entry) * mag * dir;  // +e on j, -e on i
    }
    f += fg;
    m += (state_.x.col(g) - c).cross(fg);
  }
  *force = f;
  if (moment) *moment = m;
  if (centroid) *centroid = c;
  return Status::success();
}

std::uint64_t World::state_hash() const {
  WordHash h;
  h.matrix(state_.x);
  h.matrix(state_.x_prev);
  h.matrix(state_.v);
  h.matrix(state_.target);
  h.array(state_.pinned);
  h.array(state_.alive);
  h.array(state_.grabbed);
  h.array(state_.spring_alive);
  h.value(state_.time_s);
  h.value(state_.step);
  for (const Eigen::Isometry3d& pose : obstacle_pose_) h.bytes(pose.data(), 16 * sizeof(double));
  return h.get();
}

// ---------------------------------------------------------------------------------------------
// Save and load

WorldState World::world_state() const {
  WorldState w;
  w.state = state_;
  w.integrator = integrator_->type();
  w.carried = integrator_->carried();
  w.time_step_s = dt_s_;
  w.time_step_auto = dt_auto_;
  w.recovery_scale = recovery_scale_;
  w.stiffness_scale = stiffness_scale_;
  w.damping_scale = damping_scale_;
  w.environment_damping_per_s = environment_damping_per_s_;
  w.safety_factor = safety_factor_;
  w.projective_iterations = projective_iterations_;
  w.stability = stability_;
  w.obstacle_poses = obstacle_pose_;
  w.last_check_energy_j = last_check_energy_j_;
  w.growth_checks = growth_checks_;
  w.energy_reference_pending = energy_reference_pending_;
  w.reference_energy_j = reference_energy_j_;
  w.reference_scale_j = reference_scale_j_;
  w.instability_events = instability_events_;
  return w;
}

namespace {

std::string shape(const Eigen::Matrix3Xd& m) {
  return std::to_string(m.rows()) + " x " + std::to_string(m.cols());
}

// A 3 x n matrix of finite values, or an error naming `field` and the first bad entry.
Status check_field(const char* field, const Eigen::Matrix3Xd& m, int n) {
  if (m.rows() != 3 || m.cols() != n) {
    return Status::error(std::string(field) + ": " + shape(m) + " given, the scene has 3 x " +
                         std::to_string(n));
  }
  for (Eigen::Index c = 0; c < m.cols(); ++c) {
    for (int r = 0; r < 3; ++r) {
      if (!std::isfinite(m(r, c))) {
        return Status::error(std::string(field) + "(" + std::to_string(r) + ", " +
                             std::to_string(c) + "): not finite");
      }
    }
  }
  return Status::success();
}

Status check_flags(const char* field, const std::vector<std::uint8_t>& f, std::size_t n,
                   const char* what) {
  if (f.size() != n) {
    return Status::error(std::string(field) + ": " + std::to_string(f.size()) +
                         " given, the scene has " + std::to_string(n) + " " + what);
  }
  for (std::size_t k = 0; k < f.size(); ++k) {
    if (f[k] > 1) {
      return Status::error(std::string(field) + "[" + std::to_string(k) + "]: must be 0 or 1, got " +
                           std::to_string(f[k]));
    }
  }
  return Status::success();
}

Status check_scalar(const char* field, double value, bool ok, const char* rule) {
  if (std::isfinite(value) && ok) return Status::success();
  std::ostringstream m;
  m << field << ": must be " << rule << ", got " << value;
  return Status::error(m.str());
}

}  // namespace

Status World::set_state(const WorldState& w) {
  const int n = model_.node_count();
  const std::size_t nb = model_.bodies.size();
  const State& s = w.state;
  // --- validate everything; nothing changes until it all passed ---
  for (const auto& [field, m] : {std::pair<const char*, const Eigen::Matrix3Xd*>{"x", &s.x},
                                 {"x_prev", &s.x_prev}, {"v", &s.v}, {"target", &s.target}}) {
    if (Status st = check_field(field, *m, n); !st) return st;
  }
  if (Status st = check_flags("pinned", s.pinned, n, "nodes"); !st) return st;
  if (Status st = check_flags("alive", s.alive, n, "nodes"); !st) return st;
  if (Status st = check_flags("grabbed", s.grabbed, n, "nodes"); !st) return st;
  if (Status st = check_flags("spring_alive", s.spring_alive, model_.springs.size(), "springs"); !st)
    return st;
  for (int k = 0; k < n; ++k) {
    if (!s.alive[k] && (s.pinned[k] || s.grabbed[k])) {
      return Status::error(std::string(s.pinned[k] ? "pinned" : "grabbed") + "[" +
                           std::to_string(k) + "]: node " + std::to_string(k) +
                           " is cut (alive = 0)");
    }
  }
  for (int k = 0; k < model_.spring_count(); ++k) {
    const int i = model_.springs.i[k], j = model_.springs.j[k];
    if (s.spring_alive[k] && (!s.alive[i] || !s.alive[j])) {
      return Status::error("spring_alive[" + std::to_string(k) + "]: spring " +
                           std::to_string(k) + " joins node " + std::to_string(s.alive[i] ? j : i) +
                           ", which is cut");
    }
  }
  if (Status st = check_scalar("time", s.time_s, s.time_s >= 0.0, ">= 0 s and finite"); !st)
    return st;
  if (s.step < 0) return Status::error("step: must be >= 0, got " + std::to_string(s.step));
  if (Status st = check_time_step(w.time_step_s); !st) return st;
  if (Status st = check_recovery_scale(w.recovery_scale); !st) return st;
  if (w.stiffness_scale.size() != nb || w.damping_scale.size() != nb) {
    return Status::error("stiffness_scale, damping_scale: one per body expected (" +
                         std::to_string(nb) + "), got " + std::to_string(w.stiffness_scale.size()) +
                         " and " + std::to_string(w.damping_scale.size()));
  }
  for (std::size_t b = 0; b < nb; ++b) {
    if (Status st = check_spring_scales(w.stiffness_scale[b], w.damping_scale[b]); !st) {
      return Status::error(st.message + " (body '" + model_.bodies[b].name + "')");
    }
  }
  if (Status st = check_environment_damping(w.environment_damping_per_s); !st) return st;
  if (Status st = check_safety_factor(w.safety_factor); !st) return st;
  if (Status st = check_projective_iterations(w.projective_iterations); !st) return st;
  // The estimate may be +inf (no spring limits the step), never NaN or negative.
  if (!(w.stability.omega_max_rad_per_s >= 0.0) || !std::isfinite(w.stability.omega_max_rad_per_s) ||
      !(w.stability.damping_ratio >= 0.0) || !(w.stability.critical_time_step_s > 0.0)) {
    return Status::error("stability: omega_max, damping_ratio must be >= 0 and finite, "
                         "critical_time_step > 0");
  }
  if (w.obstacle_poses.size() != model_.obstacles.size()) {
    return Status::error("obstacle_poses: " + std::to_string(w.obstacle_poses.size()) +
                         " given, the scene has " + std::to_string(model_.obstacles.size()) +
                         " obstacles");
  }
  for (std::size_t k = 0; k < w.obstacle_poses.size(); ++k) {
    const Eigen::Matrix3d r = w.obstacle_poses[k].linear();
    if (!w.obstacle_poses[k].matrix().allFinite() ||
        !(r.transpose() * r).isIdentity(1e-9) || !w.obstacle_poses[k].matrix().row(3).isApprox(
                                                      Eigen::RowVector4d(0, 0, 0, 1))) {
      return Status::error("obstacle_poses[" + std::to_string(k) +
                           "]: not a finite rigid transform");
    }
  }
  if (integrator_name(w.integrator) == "unknown") return Status::error("integrator: unknown");
  const std::size_t carried = make_integrator(w.integrator)->carried().size();
  if (w.carried.size() != carried) {
    return Status::error("carried: " + std::to_string(w.carried.size()) + " fields given, " +
                         integrator_name(w.integrator) + " carries " + std::to_string(carried));
  }
  for (const Eigen::Matrix3Xd& f : w.carried) {
    if (Status st = check_field("carried", f, n); !st) return st;
  }
  for (double e : {w.last_check_energy_j, w.reference_energy_j, w.reference_scale_j}) {
    if (!std::isfinite(e)) return Status::error("energy reference: not finite");
  }
  if (w.growth_checks < 0 || w.instability_events < 0)
    return Status::error("growth_checks, instability_events: must be >= 0");

  // --- apply: the restored estimate and dt, no restart (x_prev is part of the state) ---
  state_ = s;
  if (integrator_->type() != w.integrator) integrator_ = make_integrator(w.integrator);
  dt_s_ = w.time_step_s;
  dt_auto_ = w.time_step_auto;
  recovery_scale_ = w.recovery_scale;
  stiffness_scale_ = w.stiffness_scale;
  damping_scale_ = w.damping_scale;
  environment_damping_per_s_ = w.environment_damping_per_s;
  safety_factor_ = w.safety_factor;
  projective_iterations_ = w.projective_iterations;
  stability_ = w.stability;
  obstacle_pose_ = w.obstacle_poses;
  torn_.clear();
  instability_ = InstabilityReport{};
  instability_events_ = w.instability_events;
  live_triangles_.clear();
  for (std::size_t t = 0; t < model_.triangles.size(); ++t) {
    live_triangles_.push_back(static_cast<int>(t));
  }
  rebuild_active_springs();
  remove_dead_triangles();
  rebuild_fixed_nodes();
  integrator_->prepare(model_, active_, step_params(), state_, scratch_);
  integrator_->set_carried(w.carried);
  last_check_energy_j_ = w.last_check_energy_j;
  growth_checks_ = w.growth_checks;
  energy_reference_pending_ = w.energy_reference_pending;
  reference_energy_j_ = w.reference_energy_j;
  reference_scale_j_ = w.reference_scale_j;
  take_snapshot();
  return Status::success();
}

}  // namespace mass_spring_sim
