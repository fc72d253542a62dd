// Chooses between a step on several threads and one on the calling thread, by measuring both
// as the simulation runs (grid_kernel.cpp and central_difference.cpp use it).
#pragma once

#include <chrono>

namespace mass_spring_sim {

// Whether a central-difference step runs on its threads (the fast path's team, the general
// path's OpenMP chunks) or on the calling thread alone (the same bits either way), chosen from
// measured step times. A lock-step team loses whenever one of its threads loses its core,
// because every step waits for it: in the node, whose output thread and subscribers share the
// two cores, two threads gave the 128^2 cloth a real-time factor of 0.069 against 0.165 on one.
// The current choice runs for a window of steps, then the other runs kTrialSteps and is kept if
// it was faster by more than kMargin (mean step times, the first kWarmupSteps of each run left
// out: caches move between cores). A trial that changes nothing doubles the window up to
// kMaxWindow (the trials' cost falls to ~0.2 % of the steps); a change sets it back to
// kMinWindow.
class ThreadChoice {
 public:
  static constexpr int kTrialSteps = 64, kWarmupSteps = 4;
  static constexpr int kMinWindow = 1024, kMaxWindow = 32768;
  static constexpr double kMargin = 0.05;

  // Whether the next step runs on the team.
  bool team() const { return trial_ ? !team_ : team_; }
  // The step that team() chose took `seconds` (wall clock).
  void record(double seconds);
  // Runs step(team()), records its wall time and returns what it returned.
  template <typename Step>
  auto timed(Step&& step) {
    using Clock = std::chrono::steady_clock;
    const Clock::time_point start = Clock::now();
    auto result = step(team());
    record(std::chrono::duration<double>(Clock::now() - start).count());
    return result;
  }
  // Steps in the current window (kMinWindow..kMaxWindow), for the tests.
  int window() const { return window_; }

 private:
  bool team_ = true;   // the current choice
  bool trial_ = false;  // running the other one for kTrialSteps
  int done_ = 0;        // steps of the current run (window or trial)
  int window_ = kMinWindow;
  double kept_s_ = 0.0, trial_s_ = 0.0;  // summed step times after the warm-up steps
};

}  // namespace mass_spring_sim
