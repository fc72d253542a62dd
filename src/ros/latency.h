// The last kSamples latencies of a message path (the ~reaction topics at ~reaction_rate: from
// the end of the outer step to the messages handed to roscpp), for /diagnostics. Adding a sample
// allocates nothing; a percentile copies the window into a buffer reserved once.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <vector>

namespace mass_spring_sim {
namespace ros_layer {

class LatencyWindow {
 public:
  static constexpr std::size_t kSamples = 1024;

  LatencyWindow() { scratch_.reserve(kSamples); }
  void add(double seconds) {
    samples_[next_] = seconds;
    next_ = (next_ + 1) % kSamples;
    count_ = std::min(count_ + 1, kSamples);
  }
  std::size_t count() const { return count_; }
  // The nearest-rank percentile p in (0, 1] of the samples held [s]: the ceil(p n)-th smallest;
  // 0 without samples.
  double percentile(double p) {
    if (count_ == 0) return 0.0;
    scratch_.assign(samples_.begin(), samples_.begin() + static_cast<std::ptrdiff_t>(count_));
    const double rank = std::ceil(p * static_cast<double>(count_));
    const std::size_t k =
        static_cast<std::size_t>(std::min(std::max(rank, 1.0), static_cast<double>(count_))) - 1;
    std::nth_element(scratch_.begin(), scratch_.begin() + static_cast<std::ptrdiff_t>(k),
                     scratch_.end());
    return scratch_[k];
  }

 private:
  std::array<double, kSamples> samples_{};
  std::size_t next_ = 0, count_ = 0;
  std::vector<double> scratch_;
};

}  // namespace ros_layer
}  // namespace mass_spring_sim
