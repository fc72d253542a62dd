// Reactions (reactions.h).
#include "reactions.h"

#include <Eigen/Geometry>

namespace mass_spring_sim {

GroupLoad group_load(const Model& model, const Springs& active, const SpringIncidence& incidence,
                     const State& state, const std::vector<int>& group) {
  GroupLoad load;
  for (int g : group) load.centroid += state.x.col(g);
  load.centroid /= static_cast<double>(group.size());
  const std::vector<int>& off = incidence.offsets;
  for (int g : group) {
    Eigen::Vector3d fg = model.mass[g] * model.settings.gravity_m_per_s2;
    for (int e = off[g]; e < off[g + 1]; ++e) {
      const int entry = incidence.end[e];
      fg += SpringIncidence::sign(entry) *
            spring_force_on_j(active, SpringIncidence::spring(entry), state.x, state.v);
    }
    load.force += fg;
    load.moment += (state.x.col(g) - load.centroid).cross(fg);
  }
  return load;
}

}  // namespace mass_spring_sim
