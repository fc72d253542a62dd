// Vectors that own whole cache-line pairs, for data that different threads write (the fast
// path's row buffers, grid_kernel.h; the limit probe's, bench/probe_kernel.cpp). No Eigen here.
#pragma once

#include <cstddef>
#include <new>
#include <vector>

namespace mass_spring_sim {

// Bytes of the line pair that an x86 core moves between caches (a 64-byte line and the
// adjacent-line prefetcher's partner).
constexpr std::size_t kLinePair = 128;

// Gives every buffer whole, kLinePair-aligned line pairs. Blocks on different threads write
// their row buffers at every row; with plain vectors the heap put the end of one block's buffer
// (or the thread team's flags, which the other thread spins on) in the same line as the start of
// another's. That line went back and forth between the cores: each half of the 128^2 cloth took
// about 2x as long as alone, and two threads were no faster than one (measured 110-125 us
// against 127-135 us a step).
template <typename T>
struct LineAllocator {
  using value_type = T;
  LineAllocator() = default;
  template <typename U>
  LineAllocator(const LineAllocator<U>&) noexcept {}  // NOLINT: rebinding is implicit
  T* allocate(std::size_t n) {
    const std::size_t bytes = (n * sizeof(T) + kLinePair - 1) / kLinePair * kLinePair;
    return static_cast<T*>(::operator new(bytes, std::align_val_t{kLinePair}));
  }
  void deallocate(T* p, std::size_t) noexcept {
    ::operator delete(p, std::align_val_t{kLinePair});
  }
  template <typename U>
  bool operator==(const LineAllocator<U>&) const noexcept { return true; }
  template <typename U>
  bool operator!=(const LineAllocator<U>&) const noexcept { return false; }
};
template <typename T>
using LineVector = std::vector<T, LineAllocator<T>>;

}  // namespace mass_spring_sim
