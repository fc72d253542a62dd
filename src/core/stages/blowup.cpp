// The blow-up monitor (blowup.h).
#include "blowup.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <sstream>

#include "mass_spring_sim/core/diagnostics.h"
#include "mass_spring_sim/core/forces.h"

namespace mass_spring_sim {

namespace {

constexpr int kGrowthChecks = 3;
constexpr double kGrowthFactor = 4.0;
constexpr double kEnergyGainFactor = 10.0;
// Below this kinetic energy [J] growth is not judged (a body starting from rest).
constexpr double kEnergyFloorJ = 1e-9;

// Energies of the live nodes of chunk `chunk` (forces.h, kEnergyChunk): kinetic 1/2 m |v|^2 and
// gravitational -m g . x [J], node n in partial sum n % kEnergyLanes, the partial sums added in
// order (independent additions, as spring energies). One compiled body for the check and
// diagnostics (noinline, both sums always): a variant with the kinetic sum alone was compiled
// to other bits (GCC forms FMAs per loop body), and the check must have diagnostics' bits.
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

}  // namespace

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

BlowUpMonitor::BlowUpMonitor(const Model& model) {
  const int n = model.node_count();
  chunk_kinetic_j_.assign(energy_chunks(n), 0.0);
  chunk_gravitational_j_.assign(energy_chunks(n), 0.0);
  node_chunk_thread_.assign(energy_chunks(n), 0);
  chunk_elastic_j_.assign(energy_chunks(model.spring_count()), 0.0);
  spring_chunk_thread_.assign(energy_chunks(model.spring_count()), 0);
}

void BlowUpMonitor::assign_chunk_threads(const Integrator& integrator, int node_count,
                                         const Springs* active) {
  for (int c = 0; c < energy_chunks(node_count); ++c) {
    node_chunk_thread_[c] = integrator.node_thread(c * kEnergyChunk);
  }
  if (!active) return;
  for (int c = 0; c < energy_chunks(active->size()); ++c) {
    spring_chunk_thread_[c] = integrator.node_thread(active->i[c * kEnergyChunk]);
  }
}

EnergySums BlowUpMonitor::sums(const Model& model, const Springs& active, const State& state,
                               Integrator& integrator, bool total) {
  // Each chunk on the thread whose cache holds its nodes (springs: their first spring's node i),
  // the chunks' sums added here in chunk order: the bits of diagnostics() on any thread count.
  assign_chunk_threads(integrator, model.node_count(), total ? &active : nullptr);
  struct Pass {
    BlowUpMonitor* monitor;
    const Model* model;
    const Springs* active;
    const State* state;
    bool total;
  } pass{this, &model, &active, &state, total};
  integrator.run_on_team(
      [](void* context, int t) {
        const Pass& p = *static_cast<const Pass*>(context);
        BlowUpMonitor& m = *p.monitor;
        for (int c = 0; c < energy_chunks(p.model->node_count()); ++c) {
          if (m.node_chunk_thread_[c] != t) continue;
          const NodeEnergies e = node_energies_chunk(*p.model, *p.state, c);
          m.chunk_kinetic_j_[c] = e.kinetic_j;
          m.chunk_gravitational_j_[c] = e.gravitational_j;
        }
        if (!p.total) return;
        for (int c = 0; c < energy_chunks(p.active->size()); ++c) {
          if (m.spring_chunk_thread_[c] != t) continue;
          m.chunk_elastic_j_[c] = spring_elastic_energy_chunk(*p.active, p.state->x, c);
        }
      },
      &pass);
  EnergySums e;
  for (int c = 0; c < energy_chunks(model.node_count()); ++c) {
    e.kinetic_j += chunk_kinetic_j_[c];
    e.gravitational_j += chunk_gravitational_j_[c];
  }
  if (total) {
    for (int c = 0; c < energy_chunks(active.size()); ++c) e.elastic_j += chunk_elastic_j_[c];
  }
  return e;
}

void BlowUpMonitor::reset(const Model& model, const Springs& active, const State& state,
                          BlowUpState* memory) {
  memory->growth_checks = 0;
  memory->last_check_energy_j = node_energies(model, state).kinetic_j;
  take_reference(model, active, state, memory);
}

void BlowUpMonitor::take_reference(const Model& model, const Springs& active, const State& state,
                                   BlowUpState* memory) {
  // The energies of World::diagnostics(), summed as it sums them.
  Diagnostics d;
  const NodeEnergies e = node_energies(model, state);
  d.kinetic_energy_j = e.kinetic_j;
  d.gravitational_energy_j = e.gravitational_j;
  spring_energy_and_strain(active, state.x, &d.elastic_energy_j, &d.max_strain);
  memory->energy_reference_pending = false;
  memory->reference_energy_j = d.total_energy_j();
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  double mass = 0.0;
  for (int n = 0; n < model.node_count(); ++n) {
    if (!state.alive[n]) continue;
    lo = lo.cwiseMin(state.x.col(n));
    hi = hi.cwiseMax(state.x.col(n));
    mass += model.mass[n];
  }
  const double size = mass > 0.0 ? (hi - lo).norm() : 0.0;
  memory->reference_scale_j = d.kinetic_energy_j + d.elastic_energy_j +
                              mass * model.settings.gravity_m_per_s2.norm() * size + kEnergyFloorJ;
}

std::string BlowUpMonitor::check(const Model& model, const Springs& active, const State& state,
                                 const std::vector<int>& fixed_nodes, Integrator& integrator,
                                 bool total, BlowUpState* memory) {
  const EnergySums e = sums(model, active, state, integrator, total);
  const double ke = e.kinetic_j;
  if (memory->last_check_energy_j > kEnergyFloorJ &&
      ke > kGrowthFactor * memory->last_check_energy_j) {
    ++memory->growth_checks;
  } else {
    memory->growth_checks = 0;
  }
  memory->last_check_energy_j = ke;
  if (memory->growth_checks >= kGrowthChecks) {
    std::ostringstream m;
    m << "energy growth: kinetic energy rose more than " << kGrowthFactor << "x in each of "
      << kGrowthChecks << " checks " << kCheckEvery << " steps apart (now " << ke << " J)";
    return m.str();
  }
  for (int n : fixed_nodes) {
    // Work done by a grabbed node is real: no energy bound while one is grabbed.
    if (state.grabbed[n]) return {};
  }
  if (memory->energy_reference_pending) {
    take_reference(model, active, state, memory);
    return {};
  }
  if (!total) return {};
  // Diagnostics::total_energy_j() of the state, bit for bit: kinetic + (elastic + gravitational).
  const double gain = (ke + (e.elastic_j + e.gravitational_j)) - memory->reference_energy_j;
  if (gain > kEnergyGainFactor * memory->reference_scale_j) {
    std::ostringstream m;
    m << "energy growth: total energy rose by " << gain << " J with nothing doing work (reference "
      << memory->reference_energy_j << " J, scale " << memory->reference_scale_j << " J)";
    return m.str();
  }
  return {};
}

}  // namespace mass_spring_sim
