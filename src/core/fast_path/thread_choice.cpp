#include "fast_path/thread_choice.h"

#include <algorithm>
#include <thread>

#ifdef __linux__
#include <sched.h>
#endif

namespace mass_spring_sim {

int ThreadChoice::steps_left() const {
  if (done_ < kWarmupSteps) return kWarmupSteps - done_;
  return (trial_ ? kTrialSteps : window_) - done_;
}

void ThreadChoice::record(double seconds, int steps) {
  // A batch lies wholly in the warm-up or wholly after it (steps_left()).
  const bool measured = done_ >= kWarmupSteps;
  done_ += steps;
  double& sum = trial_ ? trial_s_ : kept_s_;
  if (measured) sum += seconds;
  if (!trial_) {
    if (done_ < window_) return;
    trial_ = true;  // the window is over: try the other choice
    done_ = 0;
    return;
  }
  if (done_ < kTrialSteps) return;
  // Mean step times of the window and of the trial, warm-up steps left out.
  const double kept = kept_s_ / (window_ - kWarmupSteps);
  const double other = trial_s_ / (kTrialSteps - kWarmupSteps);
  if (other < (1.0 - kMargin) * kept) {
    team_ = !team_;
    window_ = kMinWindow;
  } else {
    window_ = std::min(2 * window_, kMaxWindow);
  }
  trial_ = false;
  done_ = 0;
  kept_s_ = trial_s_ = 0.0;
}

void RowBalance::reset(int threads) {
  threads_ = std::max(1, std::min(threads, kMaxThreads));
  for (int t = 0; t < threads_; ++t) {
    share_[t] = 1.0 / threads_;
    slots_[t] = Slot();
  }
  steps_ = 0;
}

void RowBalance::record(int t, int rows, double seconds) {
  slots_[t].seconds += seconds;
  slots_[t].rows += rows;
}

bool RowBalance::end_step(int steps) {
  steps_ += steps;
  if (steps_ < kWindow) return false;
  steps_ = 0;
  // Speed of thread t over the window [rows / s]; a thread without a measurement keeps its share.
  double speed[kMaxThreads];
  double total = 0.0;
  for (int t = 0; t < threads_; ++t) {
    const Slot& s = slots_[t];
    speed[t] = s.seconds > 0.0 && s.rows > 0 ? s.rows / s.seconds : 0.0;
    total += speed[t];
  }
  bool measured = total > 0.0;
  for (int t = 0; t < threads_; ++t) measured = measured && speed[t] > 0.0;
  for (int t = 0; t < threads_; ++t) slots_[t] = Slot();
  if (!measured) return false;
  // share <- share + kSmoothing (speed / total speed - share); they still sum to 1.
  for (int t = 0; t < threads_; ++t) {
    share_[t] += kSmoothing * (speed[t] / total - share_[t]);
  }
  return true;
}

void RowBalance::set_shares(const double* shares) {
  for (int t = 0; t < threads_; ++t) share_[t] = shares[t];
}

int RowBalance::first_row(int t, int rows) const {
  if (t <= 0) return 0;
  if (t >= threads_) return rows;
  // Block by block: the rounded cumulative share, at least one row past the block before
  // (a thread measured slow, e.g. one that lost its core, must not end with an empty block:
  // the fast path's neighbour flags need every block to own a row), and at least one row left
  // for each block from u on.
  int begin = 0;
  double cumulative = 0.0;
  for (int u = 1; u <= t; ++u) {
    cumulative += share_[u - 1];
    const int r = static_cast<int>(cumulative * rows + 0.5);
    begin = std::max(begin + 1, std::min(r, rows - (threads_ - u)));
  }
  return begin;
}

std::pair<int, int> RowBalance::block(int t, int blocks, int rows) const {
  if (blocks == threads_) return {first_row(t, rows), first_row(t + 1, rows)};
  return {rows * t / blocks, rows * (t + 1) / blocks};
}

#ifdef __linux__
int current_cpu() { return sched_getcpu(); }

int usable_cpus() {
  cpu_set_t mask;
  if (sched_getaffinity(0, sizeof mask, &mask) != 0) return 1;
  return std::max(1, CPU_COUNT(&mask));
}

bool move_off_cpu(int cpu) {
  cpu_set_t mask;
  if (cpu < 0 || cpu >= CPU_SETSIZE || sched_getaffinity(0, sizeof mask, &mask) != 0 ||
      !CPU_ISSET(cpu, &mask) || CPU_COUNT(&mask) < 2 || sched_getcpu() != cpu) {
    return false;
  }
  cpu_set_t elsewhere = mask;
  CPU_CLR(cpu, &elsewhere);
  if (sched_setaffinity(0, sizeof elsewhere, &elsewhere) != 0) return false;
  const bool moved = sched_getcpu() != cpu;
  sched_setaffinity(0, sizeof mask, &mask);
  return moved;
}
#else
int current_cpu() { return -1; }
int usable_cpus() { return static_cast<int>(std::max(1u, std::thread::hardware_concurrency())); }
bool move_off_cpu(int) { return false; }
#endif

}  // namespace mass_spring_sim
