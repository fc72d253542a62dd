#include "mass_spring_sim/core/thread_choice.h"

#include <algorithm>

namespace mass_spring_sim {

void ThreadChoice::record(double seconds) {
  ++done_;
  double& sum = trial_ ? trial_s_ : kept_s_;
  if (done_ > kWarmupSteps) sum += seconds;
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

}  // namespace mass_spring_sim
