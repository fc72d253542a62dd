// Chooses between a step on several threads and one on the calling thread, and splits a step's
// rows among its threads, by measuring both as the simulation runs (grid_kernel.cpp and
// central_difference.cpp use them).
#pragma once

#include <chrono>
#include <utility>

#include "fast_path/line_vector.h"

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
  // How many steps may run as one timed batch with the choice of team(): up to the end of the
  // current run's warm-up steps, then up to the end of the run (window or trial), so that a batch
  // is either all warm-up or all measured and never spans two choices.
  int steps_left() const;
  // The `steps` steps (1 <= steps <= steps_left()) that team() chose took `seconds` (wall clock).
  void record(double seconds, int steps = 1);
  // Runs step(team()), records its wall time and returns what it returned; step_n(team(), n)
  // runs n <= steps_left() steps as one batch.
  template <typename Step>
  auto timed(Step&& step) {
    return timed_n([&step](bool team, int) { return step(team); }, 1);
  }
  template <typename StepN>
  auto timed_n(StepN&& step_n, int steps) {
    using Clock = std::chrono::steady_clock;
    const Clock::time_point start = Clock::now();
    auto result = step_n(team(), steps);
    record(std::chrono::duration<double>(Clock::now() - start).count(), steps);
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

// How the fast path's rows are split among its threads: in proportion to each thread's measured
// speed (rows per second of its sweeps). A lock-step step waits for its slowest thread, so an
// even split runs at the speed of the slowest core, and cores differ (the two vCPUs of the
// machine of docs/benchmarks.md by about a sixth, docs/performance.md, "Measured reasons"), and
// in the node the output thread takes part of a core. Every
// kWindow team steps each share moves halfway to its thread's measured speed over the window.
// Any split gives the same bits: every node sums its springs in the same order on any thread.
class RowBalance {
 public:
  static constexpr int kMaxThreads = 64;  // as forces.h (checked in grid_kernel.cpp)
  static constexpr int kWindow = 32;      // team steps between two updates of the shares
  static constexpr double kSmoothing = 0.5;

  // Even shares for `threads` threads; the measurements start again.
  void reset(int threads);
  // Thread t swept `rows` rows in `seconds` in this step (in a batch of steps: rows x steps).
  // Called by thread t itself: each thread writes a slot of its own (a line pair, so the
  // threads do not share cache lines).
  void record(int t, int rows, double seconds);
  // After a team step (or a batch of `steps` team steps), on the calling thread, once every
  // thread's record() is visible (the team's barrier orders them). True when the shares changed
  // (once kWindow steps have run since the last change).
  bool end_step(int steps = 1);
  // First row of thread t's block in a body of `rows` rows (t = threads gives rows): the
  // rounded cumulative share, with at least one row in every block (rows >= threads).
  int first_row(int t, int rows) const;
  // Rows [begin, end) of block t of a body split into `blocks` blocks, block t on thread t: as
  // many blocks as threads, by the measured shares (first_row); fewer (a body of fewer rows
  // than threads), evenly.
  std::pair<int, int> block(int t, int blocks, int rows) const;
  double share(int t) const { return share_[t]; }
  // Sets the shares (threads() values, positive, summing to 1), for the tests.
  void set_shares(const double* shares);
  int threads() const { return threads_; }

 private:
  struct alignas(kLinePair) Slot {
    double seconds = 0.0;
    long rows = 0;
  };
  Slot slots_[kMaxThreads];
  double share_[kMaxThreads] = {1.0};
  int threads_ = 1;
  int steps_ = 0;
};

// Where a team's threads run. The kernel wakes a sleeping thread on the vCPU of the thread that
// woke it when it judges that cheaper, and a team whose threads then take turns (one sleeps while
// the other works) stays so, for seconds, at about three times the step's time
// (docs/performance.md, "Measured reasons"). A worker that finds itself on its caller's vCPU
// moves off it (grid_kernel.cpp).
// Linux; elsewhere current_cpu() is -1 and nothing moves.
//
// The vCPU this thread runs on now, or -1 if unknown.
int current_cpu();
// CPUs this thread may run on (its affinity mask), at least 1.
int usable_cpus();
// If this thread runs on `cpu` and may run elsewhere, moves it to another of its CPUs (the kernel
// migrates it as its mask excludes `cpu`) and gives it back its mask, which leaves it where it
// now is. True if it moved. Two system calls; for a worker that found itself beside its caller.
bool move_off_cpu(int cpu);

}  // namespace mass_spring_sim
