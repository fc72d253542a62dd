// The fast paths' own threads (grid_kernel.cpp, lattice_kernel.cpp): a team whose workers wait
// for the next phase by spinning, then yielding, for a bounded time (kSpin + kYield) and then
// sleep on a condition variable, and that move off their caller's vCPU when woken onto it
// (thread_choice.h). OpenMP's default wait (libgomp spins for milliseconds) made two threads
// many times slower than one as soon as another process wanted a core: the spinning thread held
// the core that the working one needed (docs/performance.md, "Measured reasons"). And the flags
// by which the blocks of a sweep (rows of a cloth, planes of a cube) tell their neighbours what
// they have read and written.
#pragma once

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <mutex>
#include <system_error>
#include <thread>
#include <utility>
#include <vector>

#include "fast_path/line_vector.h"
#include "fast_path/thread_choice.h"

namespace mass_spring_sim {

// How long a thread that waits for the team (the next phase, the last worker, a neighbour's
// flag) keeps its core before it sleeps: kSpin spinning, about the time of a step's serial part
// (prescribed nodes, the blow-up check), then up to kYield more in which it yields its core to
// any thread that wants it after each look. The yielding part bridges a late wake-up: with
// kSpin alone, once one thread had slept through a phase, the phases after it kept finding one
// of the two asleep for seconds (docs/performance.md, "Measured reasons"); with it, that did not
// recur.
// Yielding rather than spinning keeps it cheap for a thread that shares the vCPU: a team thread
// placed there (thread_choice.h) or the node's output thread.
inline constexpr std::chrono::microseconds kSpin{50};
inline constexpr std::chrono::microseconds kYield{250};

// Waits until ready(), for about kSpin + kYield at most; returns ready().
template <typename Ready>
inline bool spin_until(Ready ready) {
  const auto start = std::chrono::steady_clock::now();
  for (int i = 1;; ++i) {
    if (ready()) return true;
#if defined(__x86_64__) || defined(__i386__)
    __builtin_ia32_pause();
#endif
    if (i % 64 == 0 && std::chrono::steady_clock::now() - start > kSpin) break;
  }
  while (std::chrono::steady_clock::now() - start < kSpin + kYield) {
    if (ready()) return true;
    std::this_thread::yield();
  }
  return ready();
}

// Waits until a neighbour's flag reaches `step` (nullptr: no neighbour): a short spin (the
// neighbour prepares a few rows at the start of the same phase), yielding the core if the
// neighbour has lost its own.
inline void wait_for(const std::atomic<std::uint64_t>* flag, std::uint64_t step) {
  if (flag == nullptr) return;
  const auto ready = [&] { return flag->load(std::memory_order_acquire) >= step; };
  while (!spin_until(ready)) std::this_thread::yield();
}

// Per block of a sweep, on a line pair of its own (written by the block's thread only): the team
// step whose prepare it has finished (its reads of the neighbours' rows or planes), and the last
// team step whose rows (prescribed nodes included) it has updated. A neighbour overwrites what
// this block read only after `prepared` says so, and reads this block's rows for its next step
// of a batch only after `updated` says so.
struct alignas(kLinePair) BlockFlags {
  std::atomic<std::uint64_t> prepared{0};
  std::atomic<std::uint64_t> updated{0};
};

// ThreadTeam: run(fn, context) calls fn(context, t) for t = 0..size-1, t = 0 on the caller, and
// returns when every call has returned. A worker that finds no work waits as spin_until says
// (kSpin + kYield), then sleeps on wake_; the caller waits for the last worker the same way
// (done_). A phase is published by bumping generation_ under mutex_, so a worker that is about
// to sleep either sees it or is already waiting when notified. No allocation in run().
class alignas(kLinePair) ThreadTeam {
 public:
  // Throws std::system_error when the system refuses a thread; the ones already started are
  // stopped and joined first (a joinable std::thread destroyed would call std::terminate).
  explicit ThreadTeam(int threads) : room_(usable_cpus() >= threads) {
    workers_.reserve(static_cast<std::size_t>(threads));
    try {
      for (int t = 1; t < threads; ++t) workers_.emplace_back([this, t] { work(t); });
    } catch (...) {
      stop();
      throw;
    }
  }
  ~ThreadTeam() { stop(); }
  ThreadTeam(const ThreadTeam&) = delete;
  ThreadTeam& operator=(const ThreadTeam&) = delete;

  void run(void (*fn)(void*, int), void* context) {
    fn_ = fn;
    context_ = context;
    pending_.store(static_cast<int>(workers_.size()), std::memory_order_relaxed);
    caller_cpu_ = room_ ? current_cpu() : -1;  // published with the phase
    {
      std::lock_guard<std::mutex> lock(mutex_);
      generation_.fetch_add(1, std::memory_order_release);
    }
    wake_.notify_all();
    fn(context, 0);
    if (spin_until([this] { return pending_.load(std::memory_order_acquire) == 0; })) return;
    std::unique_lock<std::mutex> lock(mutex_);
    done_.wait(lock, [this] { return pending_.load(std::memory_order_acquire) == 0; });
  }

 private:
  void stop() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_.store(true, std::memory_order_relaxed);
      generation_.fetch_add(1, std::memory_order_release);
    }
    wake_.notify_all();
    for (std::thread& w : workers_) w.join();
    workers_.clear();
  }

  void work(int t) {
    std::uint64_t seen = 0;
    for (;;) {
      std::uint64_t g = 0;
      const auto published = [&] {
        g = generation_.load(std::memory_order_acquire);
        return g != seen;
      };
      if (!spin_until(published)) {
        std::unique_lock<std::mutex> lock(mutex_);
        wake_.wait(lock, published);
      }
      seen = g;
      if (stop_.load(std::memory_order_relaxed)) return;  // ordered by the acquire above
      // Woken onto the caller's vCPU, this thread would take turns with it instead of working
      // beside it (thread_choice.h): it moves to another one first.
      if (caller_cpu_ >= 0 && current_cpu() == caller_cpu_) move_off_cpu(caller_cpu_);
      fn_(context_, t);
      if (pending_.fetch_sub(1, std::memory_order_acq_rel) == 1) {
        std::lock_guard<std::mutex> lock(mutex_);
        done_.notify_one();
      }
    }
  }

  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable wake_, done_;
  // Written by the caller once a phase, read by the workers' spin: a line pair of its own.
  alignas(kLinePair) std::atomic<std::uint64_t> generation_{0};
  std::atomic<bool> stop_{false};
  void (*fn_)(void*, int) = nullptr;
  void* context_ = nullptr;
  int caller_cpu_ = -1;  // the caller's vCPU when it published the phase (-1: do not move)
  const bool room_;      // a vCPU for every thread of the team: a worker may move
  // Written by the workers at the end of a phase, read by the caller's spin: another one (the
  // class is aligned, so nothing else on the heap shares it).
  alignas(kLinePair) std::atomic<int> pending_{0};
};

// A fast path's team for `threads` threads (threads - 1 workers): kept while the count stays;
// another count starts a new team and a new ThreadChoice. When the system has no thread to spare
// (a process or memory limit) there is no team (team_threads 1): the blocks run one after the
// other on the calling thread, which gives the same bits, and the next prepare retries.
inline void resize_team(int threads, std::unique_ptr<ThreadTeam>& team, int& team_threads,
                        ThreadChoice& choice) {
  if (threads == team_threads) return;
  team.reset();
  team_threads = 1;
  choice = ThreadChoice();
  if (threads <= 1) return;
  try {
    team = std::make_unique<ThreadTeam>(threads);
    team_threads = threads;
  } catch (const std::system_error&) {
  }
}

// The blocks of a sweep: for each of `bodies` bodies, in order, one block per thread t <
// min(threads, units_of(body)) (units: rows of a cloth, planes of a cube), block t of a body on
// thread t. Block has fields body and thread.
template <typename Block, typename UnitsOf>
void make_body_blocks(int threads, int bodies, UnitsOf units_of, std::vector<Block>& blocks) {
  blocks.clear();
  for (int b = 0; b < bodies; ++b) {
    const int n = std::min(threads, units_of(b));
    for (int t = 0; t < n; ++t) {
      Block blk;
      blk.body = b;
      blk.thread = t;
      blocks.push_back(blk);
    }
  }
}

// Gives each block its units [begin, end) of its body by balance.block (the measured shares):
// set(block, begin, end, units of the body).
template <typename Block, typename UnitsOf, typename Set>
void split_body_blocks(std::vector<Block>& blocks, const RowBalance& balance, UnitsOf units_of,
                       Set set) {
  for (std::size_t i = 0; i < blocks.size();) {
    const int body = blocks[i].body;
    const int units = units_of(body);
    std::size_t n = 0;
    while (i + n < blocks.size() && blocks[i + n].body == body) ++n;
    for (std::size_t t = 0; t < n; ++t) {
      const auto [begin, end] =
          balance.block(static_cast<int>(t), static_cast<int>(n), units);
      set(blocks[i + t], begin, end, units);
    }
    i += n;
  }
}

// Thread t's part of one team phase of `steps` steps (team steps first_step, first_step + 1, ...)
// of a sweep in blocks 0..blocks-1 (rows of a cloth, planes of a cube; the blocks of a body
// consecutive, in sweep order, so that b - 1 and b + 1 of the same body, body_of, are block b's
// neighbours), by the protocol of BlockFlags: each step, each block b of this thread
// (thread_of(b) == t) waits until its neighbours have updated the step before (from the phase's
// second step on: the rows of its first were updated before the phase), reads what it needs of
// them (prepare(b)) and says so (`prepared`); then it updates its rows (sweep(b, j, step, before,
// after) -> rows swept, with the neighbours' flags or nullptr: it waits for a neighbour's
// `prepared` before it overwrites what that neighbour reads, and puts its prescribed nodes at
// their targets) and says so (`updated`). Returns the rows swept and the seconds spent other
// than waiting for the step before, for RowBalance: with the waits, every thread of a batch
// measured the time of the slowest one, and the shares stopped following the threads' speeds.
template <typename ThreadOf, typename BodyOf, typename Prepare, typename Sweep>
std::pair<int, double> block_steps(int t, int blocks, int steps, std::uint64_t first_step,
                                   BlockFlags* flags, ThreadOf thread_of, BodyOf body_of,
                                   Prepare prepare, Sweep sweep) {
  using Clock = std::chrono::steady_clock;
  const Clock::time_point start = Clock::now();
  const auto neighbour = [&](int b, int d) -> const BlockFlags* {
    const int o = b + d;
    return o >= 0 && o < blocks && body_of(o) == body_of(b) ? &flags[o] : nullptr;
  };
  Clock::duration waited{0};
  int rows = 0;
  for (int j = 0; j < steps; ++j) {
    const std::uint64_t step = first_step + static_cast<std::uint64_t>(j);
    for (int b = 0; b < blocks; ++b) {
      if (thread_of(b) != t) continue;
      if (j > 0) {
        const Clock::time_point before = Clock::now();
        if (const BlockFlags* f = neighbour(b, -1)) wait_for(&f->updated, step - 1);
        if (const BlockFlags* f = neighbour(b, +1)) wait_for(&f->updated, step - 1);
        waited += Clock::now() - before;
      }
      prepare(b);
      flags[b].prepared.store(step, std::memory_order_release);
    }
    for (int b = 0; b < blocks; ++b) {
      if (thread_of(b) != t) continue;
      rows += sweep(b, j, step, neighbour(b, -1), neighbour(b, +1));
      flags[b].updated.store(step, std::memory_order_release);
    }
  }
  return {rows, std::chrono::duration<double>(Clock::now() - start - waited).count()};
}

// `steps` steps as timed batches of batch(team, n) -> steps of the n before the first that made a
// position non-finite: with a team (team_threads > 1), on it or on this thread as `choice` says,
// no batch spanning two of its choices; without, on this thread in one batch. Returns the steps
// before the first non-finite one (`steps` if none); *last_threads: the last batch's threads.
template <typename Batch>
int run_batches(int steps, int team_threads, ThreadChoice& choice, int* last_threads,
                Batch&& batch) {
  int done = 0, finite_steps = steps;
  while (done < steps) {
    int n = steps - done;
    int good = 0;
    if (team_threads > 1) {
      n = std::min(n, choice.steps_left());
      *last_threads = choice.team() ? team_threads : 1;
      good = choice.timed_n(batch, n);
    } else {
      *last_threads = 1;
      good = batch(false, n);
    }
    if (good < n && finite_steps == steps) finite_steps = done + good;
    done += n;
  }
  return finite_steps;
}

}  // namespace mass_spring_sim
