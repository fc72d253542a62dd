// Counts heap allocations made through operator new in this test binary (alloc_counter.cpp
// replaces the global operator new). Used to prove that a step allocates nothing.
#pragma once

#include <cstddef>

namespace mass_spring_sim {
namespace test {

std::size_t allocation_count();

}  // namespace test
}  // namespace mass_spring_sim
