// Sizes and alignments of the public types (abi_layout.h), under the flags this file is built
// with; ABI_LAYOUT_FN names the function.
#include "abi_layout.h"

#include "mass_spring_sim/core/scene.h"
#include "mass_spring_sim/core/session.h"
#include "mass_spring_sim/core/world.h"
#include "mass_spring_sim/core/world_state.h"

#ifndef ABI_LAYOUT_FN
#error "abi_layout.cpp is compiled with ABI_LAYOUT_FN set (CMakeLists.txt)"
#endif

namespace mass_spring_sim {
namespace test {

AbiLayout ABI_LAYOUT_FN() {
  AbiLayout out{};
  const auto add = [&out](const char* name, std::size_t value) {
    if (out.count == kAbiEntries) return;
    out.name[out.count] = name;
    out.value[out.count] = value;
    ++out.count;
  };
#define MSS_LAYOUT(T)                 \
  add("sizeof " #T, sizeof(T));       \
  add("alignof " #T, alignof(T))
  MSS_LAYOUT(Command);
  MSS_LAYOUT(WorldState);
  MSS_LAYOUT(World);
  MSS_LAYOUT(BodySpec);
  MSS_LAYOUT(Scene);
  MSS_LAYOUT(Model);
  MSS_LAYOUT(State);
  MSS_LAYOUT(Settings);
  MSS_LAYOUT(Pose3d);
  MSS_LAYOUT(Vector4dUnaligned);
  MSS_LAYOUT(Vector2dUnaligned);
#undef MSS_LAYOUT
  add("offsetof Command::values", offsetof(Command, values));
  add("offsetof WorldState::monitor", offsetof(WorldState, monitor));
  return out;
}

}  // namespace test
}  // namespace mass_spring_sim
