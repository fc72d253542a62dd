// FNV-1a, 64 bit, over the bytes of plain values: the state hash of record and replay, the
// scene fingerprint of a state file and the state file's checksum. Equal bits give equal
// hashes (doubles are hashed as their bytes: -0.0 and 0.0 differ, as they should here).
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "mass_spring_sim/core/unaligned.h"

namespace mass_spring_sim {

// The starting value of both hashes. Not the published FNV offset basis (14695981039346656037):
// one digit short. Kept as it is, since every state file's fingerprint and checksum and every
// recorded state hash depend on it (test/core/test_replay.cpp pins values).
inline constexpr std::uint64_t kHashStart = 1469598103934665603ull;
inline constexpr std::uint64_t kFnvPrime = 1099511628211ull;

// What both hashes feed in the same way: a plain value, a vector's elements, a 3xN matrix, as
// their bytes. Derived provides bytes(data, n), the mixing step.
template <typename Derived>
class HashInput {
 public:
  template <typename T>
  void value(const T& v) {
    self().bytes(&v, sizeof v);
  }
  template <typename T>
  void array(const std::vector<T>& v) {
    self().bytes(v.data(), sizeof(T) * v.size());
  }
  void matrix(const Matrix3Xd& m) { self().bytes(m.data(), sizeof(double) * m.size()); }
  std::uint64_t get() const { return h_; }

 protected:
  std::uint64_t h_ = kHashStart;

 private:
  Derived& self() { return static_cast<Derived&>(*this); }
};

class Fnv1a : public HashInput<Fnv1a> {
 public:
  void bytes(const void* data, std::size_t n) {
    const unsigned char* p = static_cast<const unsigned char*>(data);
    for (std::size_t k = 0; k < n; ++k) {
      h_ ^= p[k];
      h_ *= kFnvPrime;
    }
  }
  void text(const std::string& s) {
    value(s.size());
    bytes(s.data(), s.size());
  }
};

// The same idea a 64-bit word at a time (h = (h xor w) * prime, then h xor= h >> 29), eight
// times fewer multiplications than Fnv1a: World::state_hash, which the node computes for every
// ~state message (3 x 4 doubles per node). Each step is a bijection of h, so two inputs of the
// same length that differ in one word always hash differently. Not the bytes of Fnv1a: files
// (fingerprint, checksum) keep that one.
class WordHash : public HashInput<WordHash> {
 public:
  void bytes(const void* data, std::size_t n) {
    const unsigned char* p = static_cast<const unsigned char*>(data);
    std::size_t k = 0;
    for (; k + 8 <= n; k += 8) {
      std::uint64_t w;
      std::memcpy(&w, p + k, 8);
      mix(w);
    }
    if (k < n) {  // the tail, zero-padded, and its length (so that padding cannot collide)
      std::uint64_t w = 0;
      std::memcpy(&w, p + k, n - k);
      mix(w);
      mix(n - k);
    }
  }

 private:
  void mix(std::uint64_t w) {
    h_ = (h_ ^ w) * kFnvPrime;
    h_ ^= h_ >> 29;
  }
};

}  // namespace mass_spring_sim
