// State files (~save_state / ~load_state, World::world_state / World::set_state): the exact
// bits of a WorldState, so that a loaded state steps on bit for bit like the saved one.
//
// Binary, in the machine's byte order (a file from a machine of the other order is refused):
//   "MSSSTATE" | uint32 version (1) | uint32 byte-order tag 0x01020304 | uint64 scene fingerprint
//   (model_fingerprint) | int32 nodes N, springs S, bodies B, obstacles O | int32 integrator |
//   int32 carried fields F | then the WorldState field by field: doubles as their 8 bytes,
//   matrices 3 x N column by column, flags one byte each | uint64 FNV-1a checksum of all bytes
//   before it.
// The size follows from the header, so a file is checked against it before it is read whole.
// A file saved for another scene (another fingerprint) is refused, naming both scenes' sizes.
#pragma once

#include <cstddef>
#include <string>

#include "mass_spring_sim/core/status.h"
#include "mass_spring_sim/core/world.h"

namespace mass_spring_sim {

constexpr unsigned kStateFileVersion = 1;

// The size of the largest valid state file of `model` [bytes] (a reader's limit).
std::size_t max_state_file_bytes(const Model& model);

// The bytes of the world's state.
std::string encode_state(const World& world);
// Decodes bytes written by encode_state for `model`; errors name what is wrong (not a state
// file, version, byte order, another scene, truncated, checksum, a safety factor outside the
// range of check_safety_factor in checks.h). The other values are checked by set_state.
Status decode_state(const Model& model, const std::string& bytes, WorldState* out);

// Writes the world's state to `path` (through a temporary file in the same directory, renamed
// over it, so that a reader never sees half a file).
Status save_state_file(const World& world, const std::string& path);
// Reads `path` and restores it with World::set_state; nothing changes on error, and the
// message starts with "state file '<path>': ".
Status load_state_file(World& world, const std::string& path);

}  // namespace mass_spring_sim
