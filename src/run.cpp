#include "wingflock/run.hpp"

#include "failing.hpp"
#include "parallel.hpp"

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <deque>
#include <exception>
#include <limits>
#include <stdexcept>
#include <string>
#include <optional>
#include <semaphore>
#include <thread>
#include <tuple>
#include <utility>

namespace wingflock {

bool records_snapshot(const Scenario& scenario, std::int64_t step) {
  const OutputParams& out = scenario.output;
  return out.states_every > 0 && scenario.swarm.n_uav <= out.states_max_uav &&
         (step % out.states_every == 0 || step == scenario.simulation.steps());
}

void state_rows(const Scenario& scenario, const SwarmState& state, Workspace& ws,
                std::vector<StateRow>& rows) {
  compute_commands(scenario, state, ws);
  const std::vector<std::int32_t> slots = uav_slots(state);
  rows.resize(slots.size());
  constexpr double nan = std::numeric_limits<double>::quiet_NaN();
  for (std::size_t i = 0; i < slots.size(); ++i) {
    if (slots[i] < 0) {  // lost
      rows[i] = {{nan, nan, nan, nan, nan, nan}, {nan, nan, nan}, nan};
      continue;
    }
    const auto k = static_cast<std::size_t>(slots[i]);
    rows[i] = {state.uav[k], ws.command[k], state.nu[k]};
  }
}

std::uint64_t hash_state(const SwarmState& state) {
  std::uint64_t h = 0xcbf29ce484222325ull;
  const auto mix = [&h](const void* data, std::size_t size) {
    const auto* bytes = static_cast<const unsigned char*>(data);
    for (std::size_t k = 0; k < size; ++k) {
      h ^= bytes[k];
      h *= 0x100000001b3ull;
    }
  };
  mix(&state.t, sizeof state.t);
  const std::vector<std::int32_t> slots = uav_slots(state);  // UAV order, whatever the slots
  for (const std::int32_t k : slots) {
    if (k < 0) continue;  // lost
    const VehicleState& v = state.uav[static_cast<std::size_t>(k)];
    for (const double x : {v.x, v.y, v.h, v.V, v.psi, v.hdot}) mix(&x, sizeof x);
  }
  for (const std::int32_t k : slots) {
    if (k >= 0) mix(&state.nu[static_cast<std::size_t>(k)], sizeof(double));
  }
  return h;
}

namespace {

/// Bytes apart that two threads' data must lie for their writes not to contend for a cache line.
constexpr std::size_t cache_line = 64;

/// What the metrics of one step are measured from, taken as the step left it; the states at
/// t_k are those of the record before (or the initial ones), kept by the measuring thread.
/// The swarms measured beside their steps are too small to be sorted by cell: their slots are
/// their UAVs.
struct alignas(cache_line) StepRecord {
  double t = 0.0;                  ///< t_k
  /// states at t_k where the step took UAVs out (failures: lost); empty: the record before's
  /// `next`
  std::vector<VehicleState> now;
  std::vector<VehicleState> next;  ///< states at t_k+1
  /// The graph of t_k, as the step's bit matrix (a tenth of its rows' bytes at the paper's
  /// size, so less to move between the cores) when the step left one, else as rows.
  BitGraph bits;
  NeighborGraph graph;      ///< the graph's rows, when not given as bits
  std::vector<double> nearest2;  ///< each UAV's nearest neighbour, squared, as the step found it
  LeaderSample leader;      ///< leader at t_k
  ClampCounts clamps;       ///< clamps of the step
  LinkCounts links;         ///< links of the step

  [[nodiscard]] static std::size_t uav_id(std::size_t k) { return k; }
};
static_assert(detail::parallel_min_items <= cell_order_min_uav);

/// Measures the steps of a run, in step order, and folds them into the run's metrics. Aligned
/// to cache lines: a measurer on a thread of its own shares no line with the stepping thread's
/// data.
class alignas(cache_line) StepMeasurer {
 public:
  StepMeasurer(const Scenario& scenario, const RunHooks& hooks, RunResult& result,
               const RunMetricsAccumulator::Sums& before)
      : scenario_(scenario), hooks_(hooks), result_(result),
        accumulator_(before) {
    if (hooks.keep_series) result.series.reserve(static_cast<std::size_t>(scenario.simulation.steps()));
  }

  StepMeasurer(const StepMeasurer&) = delete;
  StepMeasurer& operator=(const StepMeasurer&) = delete;
  /// Waits for a sample still being solved (after a failed step: its result is dropped).
  ~StepMeasurer() {
    if (!solver_.joinable()) return;
    if (in_flight_) {
      solved_flag_.wait(false, std::memory_order_acquire);
      detail::set_threads(threads_before_);
    }
    closing_ = true;
    go_.release();
    solver_.join();
  }

  /// From now on, solves each sparse lambda2 sample on a thread of its own while the next
  /// steps go on, on one OpenMP thread fewer (the sample is serial: in line, one core idles
  /// through it). The steps measured meanwhile are held, then folded and reported in step
  /// order once the sample's value is in: the metrics, the series and the on_step calls are
  /// those of samples solved in line. A sample waits for the one before.
  ///
  /// One solver thread serves the whole run: a thread started per sample costs its stack's,
  /// its allocator cache's and the sample's pages anew each time, more than the sample saves
  /// at a few hundred UAVs.
  void sample_beside() {
    sample_beside_ = true;
    solver_ = std::thread([this] {
      detail::set_threads(1);
      for (;;) {
        go_.acquire();
        if (closing_) return;
        try {
          solve_sample(solving_, solved_);
        } catch (...) {
          solver_error_ = std::current_exception();
        }
        solved_flag_.store(true, std::memory_order_release);
        solved_flag_.notify_one();
      }
    });
  }

  /// Measures the step, whose slots hold the UAVs `slots` names, with its clamp counts.
  template <class Slots>
  void measure(const StepView& step, const Slots& slots, const ClampCounts& clamps,
               const LinkCounts& links) {
    taken_.taken = false;
    scratch_.defer = sample_beside_ ? &taken_ : nullptr;
    StepMetrics m = measure_step(scenario_, step, scratch_);
    StepEvents& events = scratch_.events;
    const auto uav = [&](std::int32_t slot) {
      return static_cast<std::int32_t>(slots.uav_id(static_cast<std::size_t>(slot)));
    };
    for (auto& [i, j] : events.collisions) std::tie(i, j) = std::minmax(uav(i), uav(j));  // the smaller first
    for (Incursion& in : events.incursions) in.uav = uav(in.uav);
    if (taken_.taken) {
      finish_sample();
      held_.push_back({m, events, clamps, links});
      start_sample();
    } else if (!held_.empty()) {
      held_.push_back({m, events, clamps, links});
      ++steps_beside_;
      if (solved_flag_.load(std::memory_order_acquire)) finish_sample();
    } else {
      lambda2_window_wall_s_ += m.lambda2_sample_wall_s;  // a sample solved in line, if any
      report(m, events, clamps, links);
    }
  }
  /// Measures the step of r, from the states `now` at t_k.
  void measure(const StepRecord& r, std::span<const VehicleState> now) {
    StepView step;
    step.t = r.t;
    step.now = now;
    step.next = r.next;
    if (r.bits.empty()) {
      step.graph = &r.graph;
    } else {
      step.graph = &r.bits;
    }
    step.leader = r.leader;
    step.nearest2 = r.nearest2;
    measure(step, r, r.clamps, r.links);
  }

  /// Waits for the sample being solved, if any, and reports the steps held for it; rethrows
  /// what its solver threw.
  void finish_sample() {
    if (!in_flight_) return;
    solved_flag_.wait(false, std::memory_order_acquire);
    in_flight_ = false;
    detail::set_threads(threads_before_);
    solving_ = {};  // its graph's memory back before the next sample
    window_end_ = std::chrono::steady_clock::now();
    lambda2_window_wall_s_ += std::chrono::duration<double>(window_end_ - window_start_).count();
    if (solver_error_) {
      held_.clear();
      std::rethrow_exception(std::exchange(solver_error_, nullptr));
    }
    StepMetrics& sampled = held_.front().m;
    sampled.lambda2 = solved_.lambda2;
    sampled.lambda2_largest = solved_.lambda2_largest;
    sampled.lambda2_sample_wall_s = solved_.lambda2_sample_wall_s;
    for (const Held& h : held_) report(h.m, h.events, h.clamps, h.links);
    held_.clear();
  }

  [[nodiscard]] RunMetrics result() const { return accumulator_.result(scenario_.metrics.kappa); }
  [[nodiscard]] const std::vector<ObstacleIncursions>& incursions() const {
    return accumulator_.incursions();
  }
  [[nodiscard]] RunMetricsAccumulator::Sums sums() const { return accumulator_.sums(); }
  [[nodiscard]] double lambda2_sample_wall_s() const { return lambda2_sample_wall_s_; }
  /// Wall time while a sparse sample ran: in line, the samples; beside the steps, from each
  /// sample's start to its value [s].
  [[nodiscard]] double lambda2_window_wall_s() const { return lambda2_window_wall_s_; }
  /// Steps measured while a sample ran beside them.
  [[nodiscard]] std::int64_t steps_beside_lambda2() const { return steps_beside_; }

 private:
  /// A step measured while a sample is being solved, held until its value is in.
  struct Held {
    StepMetrics m;
    StepEvents events;
    ClampCounts clamps;
    LinkCounts links;
  };

  /// Folds and reports one step's metrics.
  void report(const StepMetrics& m, const StepEvents& events, const ClampCounts& clamps,
              const LinkCounts& links) {
    accumulator_.add(m, events, clamps, links);
    lambda2_sample_wall_s_ += m.lambda2_sample_wall_s;
    if (hooks_.on_step) hooks_.on_step(m);
    if (hooks_.keep_series) result_.series.push_back(m);
  }

  /// Hands the sample just taken to the solver thread; the steps meanwhile run on one
  /// OpenMP thread fewer, the solver on one.
  void start_sample() {
    // From the sample's extraction, in the step just measured; but that ran before the sample
    // before it was joined, so the windows must not overlap (their sum is part of the wall time).
    window_start_ = std::max(window_end_,
                             std::chrono::steady_clock::now() -
                                 std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                     std::chrono::duration<double>(taken_.extract_wall_s)));
    std::swap(solving_, taken_);
    solved_flag_.store(false, std::memory_order_relaxed);
    threads_before_ = detail::max_threads();
    detail::set_threads(std::max(1, threads_before_ - 1));
    in_flight_ = true;
    go_.release();
  }

  const Scenario& scenario_;
  const RunHooks& hooks_;
  RunResult& result_;
  RunMetricsAccumulator accumulator_;
  MeasureScratch scratch_;
  double lambda2_sample_wall_s_ = 0.0;
  double lambda2_window_wall_s_ = 0.0;
  // Samples beside the steps: the one measure_step just took, the one being solved (the
  // solver's alone until it is joined) and its value, the steps held for it.
  bool sample_beside_ = false;
  Lambda2Sample taken_;
  Lambda2Sample solving_;
  StepMetrics solved_;
  std::exception_ptr solver_error_;
  std::atomic<bool> solved_flag_{false};
  bool in_flight_ = false;  ///< a sample handed to the solver and not yet finished
  bool closing_ = false;    ///< the solver's to return (written before go_ is released)
  std::binary_semaphore go_{0};  ///< a sample to solve, or closing_
  std::deque<Held> held_;
  std::int64_t steps_beside_ = 0;
  int threads_before_ = 1;
  std::chrono::steady_clock::time_point window_start_;
  std::chrono::steady_clock::time_point window_end_;  ///< the last sample's, if any
  std::thread solver_;  ///< last: joined before the rest is destroyed; serves every sample
};

/// Waits, briefly spinning, then yielding the core, until ready() holds. A step of a small
/// swarm takes microseconds: sleeping on a condition variable would cost as much as the step.
template <class Ready>
void wait_until(Ready&& ready) {
  for (int spins = 0; !ready(); ++spins) {
#if defined(__x86_64__) || defined(__i386__)
    __builtin_ia32_pause();  // lets the other thread of a shared core run meanwhile
#endif
    if (spins >= 256) std::this_thread::yield();
  }
}

/// A StepMeasurer on a thread of its own, up to `capacity` steps behind the simulation: while
/// one core steps, another measures. The steps are handed over through a ring of records
/// (single producer, single consumer) and measured in order, so the metrics, the series and
/// the on_step calls are the same as measured in line; on_step is called from the measuring
/// thread.
class alignas(cache_line) MeasuringThread {
 public:
  static constexpr std::uint64_t capacity = 128;

  /// Measures the steps of a run from the states `initial` on.
  MeasuringThread(StepMeasurer& measurer, std::vector<VehicleState> initial)
      : measurer_(measurer), now_(std::move(initial)), thread_([this] { consume(); }) {}
  MeasuringThread(const MeasuringThread&) = delete;
  MeasuringThread& operator=(const MeasuringThread&) = delete;
  /// Measures what was handed over, then stops (also when the simulation throws).
  ~MeasuringThread() { stop(); }

  /// The record to fill next, once the measurer has freed it.
  [[nodiscard]] StepRecord& next_record() {
    // The measurer's count is read again only when the ring looks full: every read of it
    // brings a cache line over from the other core.
    if (handed_ - measured_seen_ >= capacity) {
      wait_until([&] {
        measured_seen_ = tail_.load(std::memory_order_acquire);
        return handed_ - measured_seen_ < capacity || failed_.load();
      });
    }
    return ring_[handed_ % capacity];
  }
  /// Whether the measurer threw: the run cannot complete.
  [[nodiscard]] bool failed() const { return failed_.load(); }
  /// Hands the record from next_record over. The count goes to the measurer every
  /// `publish_every` records, and at the end: one line over to the other core per batch.
  void hand_over() {
    if (++handed_ % publish_every == 0) publish();
  }

  /// Waits until every step handed over is measured; rethrows what the measurer threw.
  void drain() {
    publish();
    wait_until([&] { return tail_.load(std::memory_order_acquire) == handed_ || failed_.load(); });
    measured_seen_ = handed_;
    if (failed_.load()) {
      stop();
      std::rethrow_exception(error_);
    }
  }

  /// Waits until every step handed over is measured, stops the thread, and rethrows what the
  /// measurer threw.
  void finish() {
    stop();
    if (error_) std::rethrow_exception(error_);
  }

 private:
  static constexpr std::uint64_t publish_every = 8;

  void publish() { head_.store(handed_, std::memory_order_release); }
  void consume() {
    std::uint64_t tail = 0;
    std::uint64_t head = 0;  // the records known to be handed over
    for (;;) {
      if (tail == head) {
        wait_until([&] {
          head = head_.load(std::memory_order_acquire);
          return head != tail || closing_.load();
        });
        head = head_.load(std::memory_order_acquire);  // published before closing_ was set
        if (head == tail) return;                     // closing, and all measured
      }
      if (!failed_.load()) {
        try {
          StepRecord& r = ring_[tail % capacity];
          measurer_.measure(r, r.now.empty() ? now_ : r.now);
          now_.swap(r.next);  // the next step's states at t_k; the record's storage is reused
        } catch (...) {
          error_ = std::current_exception();
          failed_.store(true);
        }
      }
      tail_.store(++tail, std::memory_order_release);
    }
  }
  void stop() {
    if (!thread_.joinable()) return;
    publish();
    closing_.store(true);
    thread_.join();
  }

  StepMeasurer& measurer_;
  std::vector<VehicleState> now_;  ///< states at t_k of the next record to measure
  std::array<StepRecord, capacity> ring_;
  // Each counter on a line of its own: each thread writes one and reads the other's.
  alignas(cache_line) std::atomic<std::uint64_t> head_{0};  ///< records handed over, as published
  alignas(cache_line) std::atomic<std::uint64_t> tail_{0};  ///< records measured
  // The stepping thread's own counts, on a line of their own.
  alignas(cache_line) std::uint64_t handed_ = 0;  ///< records handed over
  std::uint64_t measured_seen_ = 0;               ///< records measured, as last read
  alignas(cache_line) std::atomic<bool> closing_{false};
  std::atomic<bool> failed_{false};
  std::exception_ptr error_;  ///< what the measurer threw (read after the join)
  std::thread thread_;        ///< last: starts once the ring is built
};

/// The run from a checkpoint (its state moved in), its set-up timed from `start`.
RunResult run_from(const Scenario& scenario, RunCheckpoint from, const RunHooks& hooks,
                   std::chrono::steady_clock::time_point start) {
  const SnapshotSink& on_snapshot = hooks.on_snapshot;
  const ProgressSink& on_progress = hooks.on_progress;
  const std::int64_t steps = scenario.simulation.steps();
  const auto n = static_cast<std::size_t>(scenario.swarm.n_uav);
  if (from.state.initial_size() != n || from.state.nu.size() != from.state.uav.size() || from.state.step < 0 ||
      from.state.step > steps || from.state.t != static_cast<double>(from.state.step) * scenario.simulation.dt) {
    throw std::invalid_argument("resume: the checkpoint (" + std::to_string(from.state.uav.size()) +
                                " UAVs at step " + std::to_string(from.state.step) +
                                ") is not of a run of this scenario (" + std::to_string(n) +
                                " UAVs, " + std::to_string(steps) + " steps)");
  }
  (void)uav_slots(from.state);  // the ids are distinct UAVs of the swarm

  const std::int64_t first_step = from.state.step;
  RunResult result;
  SwarmState state = std::move(from.state);
  Workspace ws = make_workspace(scenario);
  result.setup_wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  SwarmState before;  // snapshot k for the sink, once the state has moved on to k + 1
  StepMeasurer measurer(scenario, hooks, result, from.metrics);
  // A swarm small enough to step on one thread, whose lambda2 is solved at every step (dense:
  // as costly as the step), is measured on a second thread, if there is one. Above
  // lambda2_max_n the metrics cost a fraction of the step, and handing the steps over costs
  // more than measuring them in line.
  const MetricsParams& mp = scenario.metrics;
  std::optional<MeasuringThread> beside;
  // The steps then keep to one thread: an OpenMP team would spin on the measurer's core after
  // each of its loops (at 128-255 UAVs the grid's search has two), and both threads stall.
  std::optional<detail::ScopedThreads> stepping_alone;
  if (hooks.measure_beside && n < detail::parallel_min_items &&
      static_cast<std::int64_t>(n) <= mp.lambda2_max_n && detail::max_threads() >= 2) {
    stepping_alone.emplace(1);
    beside.emplace(measurer, state.uav);
    ws.nearest_in_pass = false;
  }
  // A swarm measured in line solves its sparse lambda2 samples beside the steps.
  if (hooks.measure_beside && !beside && detail::max_threads() >= 2 &&
      static_cast<std::int64_t>(n) > mp.lambda2_max_n && mp.lambda2_sparse_every > 0) {
    measurer.sample_beside();
  }
  const std::int64_t progress_every = std::max<std::int64_t>(1, steps / 100);

  try {
    for (std::int64_t k = state.step; k < steps && !(beside && beside->failed()); ++k) {
      if (hooks.on_checkpoint && hooks.checkpoint_every > 0 && k > first_step &&
          k % hooks.checkpoint_every == 0) {
        if (beside) beside->drain();
        measurer.finish_sample();
        hooks.on_checkpoint({state, measurer.sums()});
      }
      const double t_k = state.t;
      const std::size_t flying = state.uav.size();
      step(scenario, state, ws);
      // The sink sees snapshot k in the slots the step took it in, where its commands are
      // those the step applied (ws holds its states and damping after the commit).
      if (on_snapshot) {
        before.step = state.step - 1;
        before.t = t_k;
        before.uav = ws.next;  // reuses its storage after the first step
        before.nu = ws.nu_next;
        before.id = state.id;
        if (!state.failures.at.empty()) before.failures = state.failures;  // its ids, the held commands
        on_snapshot(before);
      }
      // The step left snapshot k's states in ws.next, in the slots of the new ones.
      if (beside) {
        StepRecord& r = beside->next_record();
        r.t = t_k;
        if (state.uav.size() == flying) {
          r.now.clear();
        } else {
          r.now = ws.next;
        }
        r.next = state.uav;
        if (!ws.graph_bits.empty()) {
          r.bits = ws.graph_bits;
        } else {
          r.bits = {};
          r.graph.offsets = ws.graph.offsets;
          r.graph.indices = ws.graph.indices;
        }
        r.leader = ws.leader;
        r.nearest2 = ws.nearest2;
        r.clamps = ws.clamps;
        r.links = ws.links;
        beside->hand_over();
      } else {
        measurer.measure(view_of_step(ws, t_k, state.uav), state, ws.clamps, ws.links);
      }
      if (on_progress && (k + 1) % progress_every == 0) on_progress(k + 1, steps);
    }
    measurer.finish_sample();
  } catch (...) {
    // The steps held for a sample are still reported: their sinks keep what was measured.
    try {
      measurer.finish_sample();
    } catch (...) {  // the sample failed too: the step's failure is the one to report
    }
    throw;
  }
  if (beside) beside->finish();
  // The UAVs lost by T leave the final state too, as a next step would take them out.
  if (!state.failures.at.empty()) detail::leave_lost(state);
  if (on_snapshot) on_snapshot(state);  // the final snapshot, at T

  result.metrics = measurer.result();
  result.incursions = measurer.incursions();
  result.lambda2_sample_wall_s = measurer.lambda2_sample_wall_s();
  result.lambda2_window_wall_s = measurer.lambda2_window_wall_s();
  result.steps_beside_lambda2 = measurer.steps_beside_lambda2();
  result.memory = memory_use(state, ws);
  result.first_step = first_step;
  sort_by_id(state);
  result.state_hash = hash_state(state);
  result.final_state = std::move(state);
  result.wall_time_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace

RunResult simulate(const Scenario& scenario, const RunHooks& hooks) {
  const auto start = std::chrono::steady_clock::now();  // the initial draw is set-up too
  return run_from(scenario, {initial_state(scenario, scenario.simulation.seed), {}}, hooks, start);
}

RunResult resume(const Scenario& scenario, const RunCheckpoint& from, const RunHooks& hooks) {
  return run_from(scenario, from, hooks, std::chrono::steady_clock::now());
}

}  // namespace wingflock
