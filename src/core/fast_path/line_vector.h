// Vectors that own whole cache-line pairs, for data that different threads write (the fast
// path's row buffers, grid_kernel.h; the limit probe's, bench/probe_kernel.cpp). No Eigen here.
#pragma once

#include <cstddef>
#include <cstdint>
#include <new>
#include <vector>

namespace mass_spring_sim {

// Bytes of the line pair that an x86 core moves between caches (a 64-byte line and the
// adjacent-line prefetcher's partner).
constexpr std::size_t kLinePair = 128;
// Doubles in one 64-byte line.
constexpr int kLineDoubles = 8;

// Where p (8-byte aligned) lies within its 64-byte line, in doubles: 0 .. 7.
inline int line_offset(const double* p) {
  return static_cast<int>((reinterpret_cast<std::uintptr_t>(p) % 64) / sizeof(double));
}

// Gives every buffer whole, aligned units of kAlign bytes: line pairs (LineVector) or pages
// (PageVector). Blocks on different threads write their row buffers at every row; with plain
// vectors the heap put the end of one block's buffer (or the thread team's flags, which the
// other thread spins on) in the same line as the start of another's. That line went back and
// forth between the cores, and two threads were no faster than one (docs/performance.md,
// "Measured reasons").
template <typename T, std::size_t kAlign>
struct AlignedAllocator {
  using value_type = T;
  template <typename U>
  struct rebind {
    using other = AlignedAllocator<U, kAlign>;
  };
  AlignedAllocator() = default;
  template <typename U>
  AlignedAllocator(const AlignedAllocator<U, kAlign>&) noexcept {}  // NOLINT: implicit rebind
  T* allocate(std::size_t n) {
    const std::size_t bytes = (n * sizeof(T) + kAlign - 1) / kAlign * kAlign;
    return static_cast<T*>(::operator new(bytes, std::align_val_t{kAlign}));
  }
  void deallocate(T* p, std::size_t) noexcept { ::operator delete(p, std::align_val_t{kAlign}); }
  template <typename U>
  bool operator==(const AlignedAllocator<U, kAlign>&) const noexcept { return true; }
  template <typename U>
  bool operator!=(const AlignedAllocator<U, kAlign>&) const noexcept { return false; }
};
template <typename T>
using LineAllocator = AlignedAllocator<T, kLinePair>;
template <typename T>
using LineVector = std::vector<T, LineAllocator<T>>;

// Bytes of a page: the hardware prefetchers do not cross one.
constexpr std::size_t kPage = 4096;
// Whole pages: a thread that streams to the end of its buffer then prefetches nothing of
// another thread's. With the two threads' row buffers in line pairs side by side (the heap put
// the second 128 bytes past the end of the first), two threads stepped measurably slower than
// with them far apart (docs/performance.md, "Measured reasons").
template <typename T>
using PageVector = std::vector<T, AlignedAllocator<T, kPage>>;

}  // namespace mass_spring_sim
