// ThreadChoice (thread_choice.h): which way of running a step it picks from measured step times,
// when it tries the other way, and how its windows grow; step times are given, not measured.
// RowBalance: the rows of each thread from measured speeds. move_off_cpu: a thread leaves a vCPU
// and keeps its affinity mask.
#include <gtest/gtest.h>

#include <algorithm>
#include <thread>
#include <vector>

#ifdef __linux__
#include <sched.h>
#endif

#include "fast_path/thread_choice.h"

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

TEST(ThreadChoice, BatchesStopAtTheWarmupAndAtEveryChangeOfChoice) {
  // World::step_n runs up to 32 steps as one timed batch (GridKernel::step_n); steps_left()
  // cuts it where the warm-up ends and where the window or the trial ends.
  ThreadChoice c;
  const int w = ThreadChoice::kMinWindow, t = ThreadChoice::kTrialSteps,
            warm = ThreadChoice::kWarmupSteps;
  EXPECT_EQ(c.steps_left(), warm);
  c.record(1e3 * warm, warm);  // a slow warm-up batch: not counted
  EXPECT_EQ(c.steps_left(), w - warm);
  int done = warm;
  while (done < w) {  // the window in batches of at most 32 steps, 1.0 s a step
    const int n = std::min(32, c.steps_left());
    ASSERT_TRUE(c.team());
    c.record(1.0 * n, n);
    done += n;
  }
  EXPECT_EQ(done, w);  // no batch ran past the window's end
  EXPECT_FALSE(c.team());  // the trial
  EXPECT_EQ(c.steps_left(), warm);
  c.record(1e3 * warm, warm);
  EXPECT_EQ(c.steps_left(), t - warm);
  // The trial's measured steps 0.9 s each, in batches of 32 and the rest: 10 % faster, so it
  // switches, as in WarmupStepsAndSmallDifferencesChangeNothing with single steps.
  for (int left = t - warm; left > 0;) {
    const int n = std::min(32, c.steps_left());
    c.record(0.9 * n, n);
    left -= n;
  }
  EXPECT_FALSE(c.team());
  EXPECT_EQ(c.window(), w);
  EXPECT_EQ(c.steps_left(), warm);
}

// RowBalance: the rows of each thread's block follow the threads' measured speeds.

// One window of steps in which thread t sweeps rows[t] rows in seconds[t] each step; returns
// what end_step() said after the last step.
bool window(RowBalance& b, const std::vector<int>& rows, const std::vector<double>& seconds) {
  bool changed = false;
  for (int i = 0; i < RowBalance::kWindow; ++i) {
    for (std::size_t t = 0; t < rows.size(); ++t) {
      b.record(static_cast<int>(t), rows[t], seconds[t]);
    }
    changed = b.end_step();
    if (i + 1 < RowBalance::kWindow) {
      EXPECT_FALSE(changed) << "step " << i;
    }
  }
  return changed;
}

TEST(RowBalance, MovesEachShareHalfwayToItsThreadsSpeed) {
  RowBalance b;
  b.reset(2);
  EXPECT_EQ(b.first_row(1, 128), 64);  // even to begin with
  // Thread 1 takes 1.5x as long for the same rows: speeds 64 / 1 and 64 / 1.5 rows per second
  // give shares 0.6 and 0.4; the first window moves them halfway, to 0.55 and 0.45.
  ASSERT_TRUE(window(b, {64, 64}, {1.0, 1.5}));
  EXPECT_DOUBLE_EQ(b.share(0), 0.55);
  EXPECT_DOUBLE_EQ(b.share(1), 0.45);
  EXPECT_EQ(b.first_row(0, 128), 0);
  EXPECT_EQ(b.first_row(1, 128), 70);  // round(0.55 x 128 = 70.4)
  EXPECT_EQ(b.first_row(2, 128), 128);
  // With the new split (70 and 58 rows) the same speeds per row: 70 / (70 / 64) and
  // 58 / (1.5 x 58 / 64) rows per second give 0.6 and 0.4 again; the shares go to 0.575.
  ASSERT_TRUE(window(b, {70, 58}, {70.0 / 64.0, 1.5 * 58.0 / 64.0}));
  EXPECT_DOUBLE_EQ(b.share(0), 0.575);
  EXPECT_EQ(b.first_row(1, 128), 74);  // round(73.6)
}

TEST(RowBalance, ABatchOfStepsCountsAsItsSteps) {
  // A batch of team steps (GridKernel::step_n) records rows x steps and its time once per
  // thread: half a window changes nothing, the other half completes it.
  RowBalance b;
  b.reset(2);
  const int half = RowBalance::kWindow / 2;
  b.record(0, 64 * half, 1.0 * half);
  b.record(1, 64 * half, 1.5 * half);
  EXPECT_FALSE(b.end_step(half));
  b.record(0, 64 * half, 1.0 * half);
  b.record(1, 64 * half, 1.5 * half);
  ASSERT_TRUE(b.end_step(half));
  EXPECT_DOUBLE_EQ(b.share(0), 0.55);  // as MovesEachShareHalfwayToItsThreadsSpeed
  EXPECT_DOUBLE_EQ(b.share(1), 0.45);
}

TEST(RowBalance, KeepsOneRowPerBlockAndIgnoresAThreadWithoutMeasurements) {
  RowBalance b;
  b.reset(3);
  const double lopsided[3] = {0.98, 0.01, 0.01};
  b.set_shares(lopsided);
  EXPECT_EQ(b.first_row(1, 10), 8);  // round(9.8) would leave one row for two blocks
  EXPECT_EQ(b.first_row(2, 10), 9);
  const double first_empty[3] = {0.001, 0.001, 0.998};
  b.set_shares(first_empty);
  EXPECT_EQ(b.first_row(1, 10), 1);
  EXPECT_EQ(b.first_row(2, 10), 2);
  // A thread in the middle measured slow: round(11.5) = round(11.52) = 12 would leave block 1
  // empty, and the fast path's neighbour flags need a row in every block.
  const double middle_slow[3] = {0.5, 0.001, 0.499};
  b.set_shares(middle_slow);
  EXPECT_EQ(b.first_row(1, 23), 12);
  EXPECT_EQ(b.first_row(2, 23), 13);
  EXPECT_EQ(b.first_row(3, 23), 23);
  // A window in which thread 2 swept nothing (the calling thread ran the step alone) changes
  // nothing.
  b.reset(3);
  EXPECT_FALSE(window(b, {4, 3, 0}, {1.0, 1.0, 0.0}));
  EXPECT_DOUBLE_EQ(b.share(2), 1.0 / 3.0);
}

#ifdef __linux__
// Each case runs on a thread of its own, so that the test's thread keeps its own mask.
TEST(CpuPlacement, MovesOffItsCpuAndKeepsItsMask) {
  if (usable_cpus() < 2) GTEST_SKIP() << "one usable CPU: nowhere to move";
  std::thread([] {
    cpu_set_t before, after;
    ASSERT_EQ(sched_getaffinity(0, sizeof before, &before), 0);
    // The thread may migrate between reading its CPU and moving; a few tries make it certain.
    bool moved = false;
    for (int i = 0; i < 10 && !moved; ++i) moved = move_off_cpu(current_cpu());
    EXPECT_TRUE(moved);
    ASSERT_EQ(sched_getaffinity(0, sizeof after, &after), 0);
    EXPECT_TRUE(CPU_EQUAL(&before, &after));
  }).join();
}

TEST(CpuPlacement, StaysWithOneCpuAndRefusesACpuItIsNotOn) {
  std::thread([] {
    const int here = current_cpu();
    ASSERT_GE(here, 0);
    cpu_set_t one;
    CPU_ZERO(&one);
    CPU_SET(here, &one);
    ASSERT_EQ(sched_setaffinity(0, sizeof one, &one), 0);
    EXPECT_EQ(usable_cpus(), 1);
    EXPECT_FALSE(move_off_cpu(here));  // no other CPU in its mask
    EXPECT_EQ(current_cpu(), here);
    EXPECT_FALSE(move_off_cpu(here + 1));  // not on it, not even allowed there
    EXPECT_FALSE(move_off_cpu(-1));
    EXPECT_FALSE(move_off_cpu(CPU_SETSIZE));
    cpu_set_t after;
    ASSERT_EQ(sched_getaffinity(0, sizeof after, &after), 0);
    EXPECT_TRUE(CPU_EQUAL(&one, &after));
  }).join();
}
#endif

}  // namespace
}  // namespace mass_spring_sim
