// The one sweeper of both fast paths (grid_kernel.h: rows of cloths; lattice_kernel.h: planes of
// cubes). A sweep updates a body unit by unit (a row, a plane) in place; the sweeper splits each
// body's units into contiguous blocks, one per thread, and runs a batch of steps on its team or
// on the calling thread. It owns what both paths did alike: the blocks, the team
// (thread_team.h), the measured choice between the team and the calling thread (ThreadChoice),
// the measured shares of the units (RowBalance, thread_choice.h) and the blocks' flags
// (BlockFlags). A fast path owns one and gives a batch its policy for a block: prepare(b) reads
// what block b needs of its neighbours' units, sweep(b, ...) updates the block's units. Bits do
// not depend on the split or the thread count: every unit is computed from the same inputs by
// the same code (the paths' own headers say how).
#pragma once

#include <algorithm>
#include <cstdint>
#include <memory>
#include <utility>
#include <vector>

#include "fast_path/thread_choice.h"
#include "fast_path/thread_team.h"

namespace mass_spring_sim {

// Units [begin, end) of body `body` (rows of a cloth, planes of a cube), swept by team thread
// `thread` (block t of a body: thread t). The blocks of a body are consecutive, in sweep order.
struct SweepBlock {
  int body = 0, begin = 0, end = 0, thread = 0;
};

class BlockSweeper {
 public:
  // The blocks of `units.size()` bodies, body b of units[b] units, for `threads` threads (at
  // most kMaxThreads): min(threads, units[b]) blocks of body b, split by the measured shares;
  // starts threads - 1 workers unless the team already has that count. Allocates.
  void make_blocks(int threads, const std::vector<int>& units) {
    threads = std::max(1, std::min(threads, kMaxThreads));
    units_ = units;
    make_body_blocks(threads, static_cast<int>(units_.size()),
                     [this](int b) { return units_[b]; }, blocks_);
    flags_ = std::make_unique<BlockFlags[]>(blocks_.size());
    finite_steps_.assign(blocks_.size(), 0);
    team_steps_ = 0;
    blocks_threads_ = threads;
    if (threads != balance_.threads()) balance_.reset(threads);
    split();
    resize_team(threads, team_, team_threads_, choice_);
  }
  // No blocks (the next batch makes them); the team stays for the next build with its count.
  void clear() {
    blocks_.clear();
    blocks_threads_ = 0;
  }
  const std::vector<SweepBlock>& blocks() const { return blocks_; }
  // The thread count the blocks were made for (0: none made).
  int blocks_threads() const { return blocks_threads_; }
  // Threads the last batch ran on: the team's, or 1 while ThreadChoice finds one thread faster.
  int last_step_threads() const { return last_step_threads_; }

  // fn(context, t) for every t < last_step_threads(), t = 0 on this thread.
  void run_on_team(void (*fn)(void*, int), void* context) {
    if (last_step_threads_ > 1 && team_) {
      team_->run(fn, context);
    } else {
      fn(context, 0);
    }
  }

  // For the tests: the shares of the team's threads (RowBalance::set_shares; the blocks follow)
  // and the units [begin, end) of body 0's block t.
  void set_shares(const double* shares) {
    balance_.set_shares(shares);
    split();
  }
  std::pair<int, int> block_units(int t) const {
    for (const SweepBlock& b : blocks_) {
      if (b.body == 0 && b.thread == t) return {b.begin, b.end};
    }
    return {0, 0};
  }

  // `steps` steps as timed batches (run_batches, thread_team.h): batch(team, n) runs n steps,
  // on the team or on this thread, usually by run_batch below. Returns the steps before the
  // first non-finite one.
  template <typename Batch>
  int step_n(int steps, int threads, Batch&& batch) {
    return run_batches(steps, threads > 1 && team_ ? team_threads_ : 1, choice_,
                       &last_step_threads_, batch);
  }

  // n steps of every block, on the team (team) or on this thread:
  //   prepare(b): block b reads what it needs of its neighbours' units;
  //   sweep(b, last, before, after, step) -> false if a position became non-finite: block b
  //     updates its units in place (last: the batch's last step, the one that writes v). Before
  //     it overwrites its first unit it waits for `before`'s `prepared` to reach `step`, before
  //     its last for `after`'s (the neighbours before and after it in sweep order; nullptr: no
  //     neighbour, or this thread alone);
  //   prescribe_block(b) on the team after block b's sweep, prescribe_all() on this thread after
  //     every block's: the prescribed nodes put at their targets.
  // On the team the n steps are one phase (block_steps, thread_team.h): no barrier between
  // steps. Returns the steps before the first that made a position non-finite (n if none);
  // runs all n either way.
  template <typename Prepare, typename Sweep, typename PrescribeBlock, typename PrescribeAll>
  int run_batch(bool team, int n, Prepare& prepare, Sweep& sweep, PrescribeBlock& prescribe_block,
                PrescribeAll& prescribe_all) {
    const int nb = static_cast<int>(blocks_.size());
    std::fill(finite_steps_.begin(), finite_steps_.end(), n);
    if (!team) {
      for (int j = 0; j < n; ++j) {
        for (int b = 0; b < nb; ++b) prepare(b);
        for (int b = 0; b < nb; ++b) {
          const bool finite = sweep(b, j + 1 == n, nullptr, nullptr, std::uint64_t{0});
          if (!finite && finite_steps_[b] == n) finite_steps_[b] = j;
        }
        prescribe_all();
      }
    } else {
      run_phase(n, prepare, sweep, prescribe_block);
    }
    int finite_steps = n;
    for (int f : finite_steps_) finite_steps = std::min(finite_steps, f);
    return finite_steps;
  }

 private:
  // The n steps as one phase of the team. In each, a thread first reads what its blocks need of
  // the neighbours' units once those neighbours have updated them in the step before, and says
  // so (`prepared`); then it updates its units, a unit that a neighbour reads only after that
  // neighbour's `prepared` says it has read it, puts its prescribed nodes at their targets and
  // says so (`updated`). The shares move between batches only.
  template <typename Prepare, typename Sweep, typename PrescribeBlock>
  void run_phase(int n, Prepare& prepare, Sweep& sweep, PrescribeBlock& prescribe_block) {
    struct Phase {
      BlockSweeper* self;
      Prepare* prepare;
      Sweep* sweep;
      PrescribeBlock* prescribe_block;
      int blocks, steps;
      std::uint64_t first_step;  // team step of the batch's first step (flags count on)
    } phase{this, &prepare, &sweep, &prescribe_block, static_cast<int>(blocks_.size()), n,
            team_steps_ + 1};
    team_steps_ += static_cast<std::uint64_t>(n);
    team_->run(
        [](void* c, int t) {
          const Phase& p = *static_cast<const Phase*>(c);
          BlockSweeper& self = *p.self;
          const auto [units, seconds] = block_steps(
              t, p.blocks, p.steps, p.first_step, self.flags_.get(),
              [&](int b) { return self.blocks_[b].thread; },
              [&](int b) { return self.blocks_[b].body; }, [&](int b) { (*p.prepare)(b); },
              [&](int b, int j, std::uint64_t step, const BlockFlags* before,
                  const BlockFlags* after) {
                const bool finite = (*p.sweep)(b, j + 1 == p.steps, before, after, step);
                if (!finite && self.finite_steps_[b] == p.steps) self.finite_steps_[b] = j;
                (*p.prescribe_block)(b);
                return self.blocks_[b].end - self.blocks_[b].begin;
              });
          self.balance_.record(t, units, seconds);
        },
        &phase);
    // Every thread's record is visible here (the team's end); the boundaries move between
    // batches.
    if (balance_.end_step(n)) split();
  }

  // Each block's units by the measured shares (no allocation).
  void split() {
    split_body_blocks(blocks_, balance_, [this](int b) { return units_[b]; },
                      [](SweepBlock& blk, int begin, int end, int) {
                        blk.begin = begin;
                        blk.end = end;
                      });
  }

  std::vector<int> units_;  // per body
  std::vector<SweepBlock> blocks_;
  std::vector<int> finite_steps_;  // per block: steps of the batch before its first non-finite
  std::unique_ptr<BlockFlags[]> flags_;  // per block
  std::uint64_t team_steps_ = 0;
  int blocks_threads_ = 0;
  std::unique_ptr<ThreadTeam> team_;  // team_threads_ - 1 workers; none for one thread
  int team_threads_ = 1;
  ThreadChoice choice_;  // team or one thread, by measurement (reset with the team)
  RowBalance balance_;   // the units of each thread's blocks, by measurement
  int last_step_threads_ = 1;
};

}  // namespace mass_spring_sim
