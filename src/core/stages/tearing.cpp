// Tearing (tearing.h).
#include "tearing.h"

#include <algorithm>
#include <utility>

namespace mass_spring_sim {

bool tear_overstretched(const Model& model, const Springs& active,
                        const std::vector<int>& active_index, State* state,
                        std::vector<int>* torn) {
  bool any = false;
  for (int s = 0; s < active.size(); ++s) {
    const double l = (state->x.col(active.i[s]) - state->x.col(active.j[s])).norm();
    if (l > model.springs.tear_length[active_index[s]]) {
      state->spring_alive[active_index[s]] = 0;
      torn->push_back(active_index[s]);
      any = true;
    }
  }
  return any;
}

void remove_dead_triangles(const Model& model, const State& state, std::vector<int>* live) {
  // A triangle lives while its three nodes do and no spring along one of its edges was torn.
  std::vector<std::pair<int, int>> torn_edges;
  for (std::size_t k = 0; k < state.spring_alive.size(); ++k) {
    const int a = model.springs.i[k], b = model.springs.j[k];
    if (!state.spring_alive[k] && state.alive[a] && state.alive[b]) {
      torn_edges.emplace_back(std::min(a, b), std::max(a, b));
    }
  }
  std::sort(torn_edges.begin(), torn_edges.end());
  auto torn = [&](int a, int b) {
    return std::binary_search(torn_edges.begin(), torn_edges.end(),
                              std::make_pair(std::min(a, b), std::max(a, b)));
  };
  live->erase(
      std::remove_if(live->begin(), live->end(),
                     [&](int t) {
                       const auto& tri = model.triangles[t];
                       return !state.alive[tri[0]] || !state.alive[tri[1]] ||
                              !state.alive[tri[2]] || torn(tri[0], tri[1]) ||
                              torn(tri[1], tri[2]) || torn(tri[2], tri[0]);
                     }),
      live->end());
}

}  // namespace mass_spring_sim
