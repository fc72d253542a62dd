// FNV-1a, 64 bit, over the bytes of plain values: the state hash of record and replay, the
// scene fingerprint of a state file and the state file's checksum. Equal bits give equal
// hashes (doubles are hashed as their bytes: -0.0 and 0.0 differ, as they should here).
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace mass_spring_sim {

class Fnv1a {
 public:
  void bytes(const void* data, std::size_t n) {
    const unsigned char* p = static_cast<const unsigned char*>(data);
    for (std::size_t k = 0; k < n; ++k) {
      h_ ^= p[k];
      h_ *= 1099511628211ull;  // FNV prime
    }
  }
  template <typename T>
  void value(const T& v) {
    bytes(&v, sizeof v);
  }
  template <typename T>
  void array(const std::vector<T>& v) {
    bytes(v.data(), sizeof(T) * v.size());
  }
  void matrix(const Eigen::Matrix3Xd& m) { bytes(m.data(), sizeof(double) * m.size()); }
  void text(const std::string& s) {
    value(s.size());
    bytes(s.data(), s.size());
  }
  std::uint64_t get() const { return h_; }

 private:
  std::uint64_t h_ = 1469598103934665603ull;  // FNV offset basis
};

}  // namespace mass_spring_sim
