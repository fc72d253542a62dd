// ThreadChoice (thread_choice.h): which way of running a step it picks from measured step times,
// when it tries the other way, and how its windows grow; step times are given, not measured.
#include <gtest/gtest.h>

#include <vector>

#include "mass_spring_sim/core/thread_choice.h"

namespace mass_spring_sim {
namespace {

// Runs `steps` steps of a ThreadChoice whose team steps take `team_s` and whose one-thread steps
// take `alone_s`; returns what each step used (true: the team).
std::vector<bool> choices(ThreadChoice& c, int steps, double team_s, double alone_s) {
  std::vector<bool> used;
  for (int i = 0; i < steps; ++i) {
    used.push_back(c.team());
    c.record(used.back() ? team_s : alone_s);
  }
  return used;
}

int count_team(const std::vector<bool>& used, int begin, int end) {
  int n = 0;
  for (int i = begin; i < end; ++i) n += used[i] ? 1 : 0;
  return n;
}

TEST(ThreadChoice, KeepsAFasterTeamAndTriesOneThreadLessAndLessOften) {
  ThreadChoice c;
  const int w = ThreadChoice::kMinWindow, t = ThreadChoice::kTrialSteps;
  const std::vector<bool> used = choices(c, w + t + 2 * w + t + 10, 1.0, 1.5);
  EXPECT_EQ(count_team(used, 0, w), w);                  // the first window: the team
  EXPECT_EQ(count_team(used, w, w + t), 0);              // the trial: one thread
  EXPECT_EQ(count_team(used, w + t, w + t + 2 * w), 2 * w);  // it lost: a window twice as long
  EXPECT_EQ(count_team(used, w + t + 2 * w, w + t + 2 * w + t), 0);
  EXPECT_EQ(c.window(), 4 * w);
  // The window stops growing at kMaxWindow.
  choices(c, 40 * ThreadChoice::kMaxWindow, 1.0, 1.5);
  EXPECT_EQ(c.window(), ThreadChoice::kMaxWindow);
}

TEST(ThreadChoice, SwitchesToOneThreadWhenTheTeamIsSlowerAndBackWhenItPaysAgain) {
  // The node's case: the team 2.4x slower than one thread (its threads lose their cores).
  ThreadChoice c;
  const int w = ThreadChoice::kMinWindow, t = ThreadChoice::kTrialSteps;
  // All but the last step of the second window on one thread.
  std::vector<bool> used = choices(c, 4 * w + 2 * t - 1, 2.4, 1.0);
  EXPECT_EQ(count_team(used, 0, w), w);
  EXPECT_EQ(count_team(used, w, w + t), 0);          // the trial on one thread wins
  EXPECT_EQ(count_team(used, w + t, 2 * w + t), 0);  // one thread from then on, a new window
  EXPECT_EQ(count_team(used, 2 * w + t, 2 * w + 2 * t), t);  // the team tried, and lost again
  EXPECT_EQ(count_team(used, 2 * w + 2 * t, 4 * w + 2 * t - 1), 0);  // a window twice as long
  EXPECT_EQ(c.window(), 2 * w);
  // The cores free up: the team is faster again and takes over at its next trial.
  used = choices(c, 1 + t, 0.5, 1.0);
  EXPECT_FALSE(used[0]);  // the window's last step
  EXPECT_EQ(count_team(used, 1, 1 + t), t);
  EXPECT_TRUE(c.team());
  EXPECT_EQ(c.window(), w);
}

TEST(ThreadChoice, WarmupStepsAndSmallDifferencesChangeNothing) {
  ThreadChoice c;
  const int w = ThreadChoice::kMinWindow, t = ThreadChoice::kTrialSteps;
  choices(c, w, 1.0, 0.0);
  // The trial's first kWarmupSteps are slow (caches moving), the rest 3 % faster: within
  // kMargin, so the team stays.
  for (int i = 0; i < t; ++i) {
    ASSERT_FALSE(c.team()) << i;
    c.record(i < ThreadChoice::kWarmupSteps ? 100.0 : 0.97);
  }
  EXPECT_TRUE(c.team());
  EXPECT_EQ(c.window(), 2 * w);
  // The same trial 10 % faster switches, however slow its warm-up steps were.
  choices(c, 2 * w, 1.0, 0.0);
  for (int i = 0; i < t; ++i) c.record(i < ThreadChoice::kWarmupSteps ? 100.0 : 0.9);
  EXPECT_FALSE(c.team());
  EXPECT_EQ(c.window(), w);
}

}  // namespace
}  // namespace mass_spring_sim
