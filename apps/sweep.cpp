// `wingflock sweep`: many runs from a sweep file, on this machine's cores or across MPI ranks,
// into one results folder that a killed sweep resumes (docs/sweeps.md).

#include "cli.hpp"
#include "hdf5_writer.hpp"
#include "mpi_transport.hpp"

#include "wingflock/reproduce.hpp"
#include "wingflock/run_folder.hpp"
#include "wingflock/sweep.hpp"

#include <fmt/format.h>

#include <dlfcn.h>
#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <set>
#include <sstream>
#include <thread>

namespace wingflock::cli {

namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;

/// Runs done, rate and time left on stderr: a line rewritten in place on a terminal, a plain
/// line every 10 s elsewhere (a batch job's log).
class SweepProgress {
 public:
  SweepProgress(std::int64_t total, std::int64_t done)
      : total_(total), first_(done), terminal_(isatty(STDERR_FILENO) != 0) {}
  ~SweepProgress() {
    if (shown_ && terminal_) fmt::print(stderr, "\n");
  }
  void operator()(std::int64_t done) {
    const double elapsed = std::chrono::duration<double>(Clock::now() - start_).count();
    const double every = terminal_ ? 0.5 : 10.0;
    if (elapsed < last_ + every && done < total_) return;
    if (done == total_ && !shown_) return;  // quick sweeps stay quiet
    last_ = elapsed;
    shown_ = true;
    const double rate = static_cast<double>(done - first_) / std::max(elapsed, 1e-9);
    const double left = rate > 0.0 ? static_cast<double>(total_ - done) / rate : 0.0;
    fmt::print(stderr, "{}sweep: {}/{} runs, {:.1f} runs/s, ~{:.0f} s left{}", terminal_ ? "\r" : "",
               done, total_, rate, left, terminal_ ? "   " : "\n");
    std::fflush(stderr);
  }

 private:
  std::int64_t total_, first_;
  bool terminal_;
  bool shown_ = false;
  double last_ = 0.0;
  Clock::time_point start_ = Clock::now();
};

/// A row as the log and the ranks' messages carry it: `index wall_s row`.
std::string encode_row(const SweepPlan::Row& r) { return fmt::format("{} {:.6f} {}", r.index, r.wall_s, r.text); }

/// The row of encode_row's text; false where the text is not one (a line a kill cut short).
bool decode_row(const std::string& s, SweepPlan::Row& r) {
  const std::size_t a = s.find(' ');
  const std::size_t b = a == std::string::npos ? a : s.find(' ', a + 1);
  if (b == std::string::npos) return false;
  r.index = std::stoll(s.substr(0, a));
  r.wall_s = std::stod(s.substr(a + 1, b - a - 1));
  r.text = s.substr(b + 1);
  return true;
}

/// The results folder's log of finished runs, one line a run (`index wall_s row`), appended as
/// they finish: a kill loses none written, and the disk has them within a second.
class RowLog {
 public:
  static constexpr const char* name = "rows.log";

  /// The rows a log holds: complete lines only (a kill may cut the last), each run once.
  static std::vector<SweepPlan::Row> read(const fs::path& path) {
    std::ifstream in(path, std::ios::binary);
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::vector<SweepPlan::Row> rows;
    std::set<std::int64_t> seen;
    std::size_t begin = 0;
    for (std::size_t end; (end = text.find('\n', begin)) != std::string::npos; begin = end + 1) {
      SweepPlan::Row r;
      if (!decode_row(text.substr(begin, end - begin), r)) continue;
      if (seen.insert(r.index).second) rows.push_back(std::move(r));
    }
    return rows;
  }

  explicit RowLog(const fs::path& path) : path_(path) {
    fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
    if (fd_ < 0) throw OutputError(fmt::format("{}: cannot open: {}", path.string(), std::strerror(errno)));
  }
  RowLog(const RowLog&) = delete;
  RowLog& operator=(const RowLog&) = delete;
  ~RowLog() {
    ::fdatasync(fd_);
    ::close(fd_);
  }

  void append(const SweepPlan::Row& r) {
    const std::string line = encode_row(r) + "\n";
    std::lock_guard lock(mutex_);
    if (::write(fd_, line.data(), line.size()) != static_cast<ssize_t>(line.size())) {
      throw OutputError(fmt::format("{}: cannot append: {}", path_.string(), std::strerror(errno)));
    }
    if (Clock::now() > synced_ + std::chrono::seconds(1)) {
      ::fdatasync(fd_);
      synced_ = Clock::now();
    }
  }

 private:
  fs::path path_;
  int fd_ = -1;
  std::mutex mutex_;
  Clock::time_point synced_ = Clock::now();
};

/// What the results folder holds: nothing yet, this sweep's partial or whole results, or
/// another sweep's (refused).
enum class FolderState { fresh, partial, complete };

FolderState prepare_folder(const fs::path& out, const SweepSpec& spec, bool resume) {
  std::error_code ec;
  if (!fs::exists(out, ec)) {
    if (!fs::create_directories(out, ec)) {
      throw OutputError(fmt::format("{}: cannot create the results folder: {}", out.string(), ec.message()));
    }
    write_text_file(out / "sweep.yaml", spec.text);
    return FolderState::fresh;
  }
  const fs::path recorded = out / "sweep.yaml";
  if (!fs::exists(recorded, ec)) {
    if (fs::is_directory(out, ec) && fs::is_empty(out, ec)) {
      write_text_file(recorded, spec.text);
      return FolderState::fresh;
    }
    throw OutputError(fmt::format("{}: exists and holds no sweep (choose another folder with --out)", out.string()));
  }
  std::ifstream in(recorded, std::ios::binary);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (text != spec.text) {
    throw OutputError(fmt::format(
        "{}: holds the results of another sweep (its sweep.yaml differs from {}); results of two "
        "sweeps are never mixed: choose another folder with --out, or run the sweep file that "
        "folder holds", out.string(), spec.file.string()));
  }
  if (fs::exists(out / "results.csv", ec)) return FolderState::complete;
  if (!resume) {
    throw OutputError(fmt::format("{}: holds this sweep's partial results; add --resume to run only "
                                  "what is missing", out.string()));
  }
  return FolderState::partial;
}

/// A plugin beside the program (libwingflock_mpi.so, libwingflock_h5writer.so), loaded now,
/// and its entry point; `what` says what it is for, in the message where it is missing.
void* plugin_symbol(const char* file, const char* symbol, const char* what) {
  std::error_code ec;
  const fs::path plugin = fs::read_symlink("/proc/self/exe", ec).parent_path() / file;
  // Global: Open MPI's own components, which it loads in turn, need libmpi's symbols.
  void* handle = dlopen(plugin.c_str(), RTLD_NOW | RTLD_GLOBAL);
  if (!handle) {
    throw std::runtime_error(fmt::format("{}: {} needs it ({}); build wingflock again after "
                                         "scripts/install-deps", plugin.string(), what, dlerror()));
  }
  void* entry = dlsym(handle, symbol);
  if (!entry) throw std::runtime_error(fmt::format("{}: not wingflock's plugin (no {})", plugin.string(), symbol));
  return entry;
}

/// The tables, each file complete or absent.
void write_tables(const fs::path& out, const SweepPlan& plan, const std::vector<SweepPlan::Row>& rows) {
  const SweepTables t = sweep_tables(plan, rows);
  write_text_file(out / "cells.csv", t.cells_csv);
  write_text_file(out / "cells.md", t.cells_markdown);
  write_text_file(out / "timings.csv", t.timings_csv);
  const fs::path h5 = out / "results.h5";
  const fs::path partial = h5.string() + ".partial";
  decltype(&wingflock_write_sweep_hdf5) write_h5 = nullptr;
  try {
    write_h5 = reinterpret_cast<decltype(write_h5)>(
        plugin_symbol("libwingflock_h5writer.so", "wingflock_write_sweep_hdf5", "writing results.h5"));
  } catch (const std::runtime_error& e) {
    throw OutputError(fmt::format("{}: cannot write results.h5: {} (the runs are in rows.log: "
                                  "--resume writes the tables)", out.string(), e.what()));
  }
  if (std::string error; write_h5(partial.c_str(), &plan, &rows, &error) != 0) throw OutputError(error);
  fs::rename(partial, h5);
  write_text_file(out / "results.csv", t.results_csv);  // last: it marks the sweep complete
}

/// A test hook: the process stops (SIGSTOP) once this many rows are in the log.
std::int64_t pause_after_rows() {
  const char* v = std::getenv("WINGFLOCK_SWEEP_PAUSE_AFTER");
  return v ? std::strtoll(v, nullptr, 10) : -1;
}

/// The runs of the plan not among `done`.
std::vector<std::int64_t> missing_runs(const SweepPlan& plan, const std::vector<SweepPlan::Row>& done) {
  std::vector<char> have(static_cast<std::size_t>(plan.runs()), 0);
  for (const auto& r : done) {
    if (r.index >= 0 && r.index < plan.runs()) have[static_cast<std::size_t>(r.index)] = 1;
  }
  std::vector<std::int64_t> out;
  for (std::int64_t i = 0; i < plan.runs(); ++i) {
    if (!have[static_cast<std::size_t>(i)]) out.push_back(i);
  }
  return out;
}

/// The runs on `jobs` threads of this process.
void run_locally(const SweepPlan& plan, const std::vector<std::int64_t>& todo, unsigned jobs,
                 const fs::path& out, RowLog& log, std::vector<SweepPlan::Row>& rows) {
  SweepProgress progress(plan.runs(), static_cast<std::int64_t>(rows.size()));
  const std::int64_t pause_at = pause_after_rows();
  auto done = static_cast<std::int64_t>(rows.size());
  std::vector<SweepPlan::Row> fresh = run_sweep_rows(plan, todo, jobs, [&](const SweepPlan::Row& row) {
    log.append(row);
    progress(++done);
    if (done == pause_at) std::raise(SIGSTOP);
  }, out / "runs");
  rows.insert(rows.end(), std::make_move_iterator(fresh.begin()), std::make_move_iterator(fresh.end()));
}

// ---------------------------------------------------------------------------------------------
// Across MPI ranks: rank 0 hands out batches of runs as ranks ask, collects their rows and
// writes everything; it runs runs itself between messages. Only rank 0 touches the results
// folder: the ranks need the sweep file and its scenarios, not a shared file system.

enum Tag : int { tag_request = 1, tag_batch = 2, tag_row = 3, tag_stop = 4 };

/// Whether the process was started by an MPI launcher.
bool under_mpi() {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK"}) {
    if (std::getenv(v)) return true;
  }
  return false;
}

/// The MPI plugin's table (without it, a sweep under mpirun says what to install).
const WingflockMpi* load_mpi() {
  const auto get = reinterpret_cast<const WingflockMpi* (*)()>(plugin_symbol(
      "libwingflock_mpi.so", "wingflock_mpi",
      "a sweep started by mpirun (MPI support comes with libopenmpi-dev)"));
  return get();
}


std::string receive(const WingflockMpi& mpi, int source, int tag, std::size_t size) {
  std::string data(size, '\0');
  mpi.recv(source, tag, data.data(), size);
  return data;
}

/// Rank 0: hands out `todo`, appends every row to the log; returns when every rank stopped.
void coordinate(const WingflockMpi& mpi, const SweepPlan& plan, std::vector<std::int64_t> todo,
                const fs::path& out, RowLog& log, std::vector<SweepPlan::Row>& rows) {
  const int ranks = mpi.size();
  SweepProgress progress(plan.runs(), static_cast<std::int64_t>(rows.size()));
  std::reverse(todo.begin(), todo.end());  // handed out from the back: run order
  const std::size_t expected = rows.size() + todo.size();
  int stopped = 0;
  const std::int64_t pause_at = pause_after_rows();
  const auto take = [&](std::size_t count) {
    std::vector<std::int64_t> batch;
    while (batch.size() < count && !todo.empty()) {
      batch.push_back(todo.back());
      todo.pop_back();
    }
    return batch;
  };
  const auto add = [&](SweepPlan::Row row) {
    log.append(row);
    rows.push_back(std::move(row));
    progress(static_cast<std::int64_t>(rows.size()));
    if (static_cast<std::int64_t>(rows.size()) == pause_at) std::raise(SIGSTOP);
  };
  while (stopped < ranks - 1 || rows.size() < expected) {
    int source = 0, tag = 0;
    std::size_t size = 0;
    const bool idle = todo.empty();
    if (mpi.probe(idle ? 1 : 0, &source, &tag, &size)) {
      const std::string data = receive(mpi, source, tag, size);
      if (tag == tag_row) {
        SweepPlan::Row row;
        if (!decode_row(data, row)) throw std::runtime_error(fmt::format("rank {} sent a malformed row", source));
        add(std::move(row));
      } else if (tag == tag_request) {
        // Batches shrink as the sweep ends, so that the ranks finish together.
        const std::size_t count = std::clamp<std::size_t>(todo.size() / (4 * static_cast<std::size_t>(ranks)), 1, 16);
        const std::vector<std::int64_t> batch = take(count);
        if (batch.empty()) {
          mpi.send(source, tag_stop, nullptr, 0);
          ++stopped;
        } else {
          std::string text;
          for (const std::int64_t i : batch) text += fmt::format("{} ", i);
          mpi.send(source, tag_batch, text.data(), text.size());
        }
      }
      continue;
    }
    if (!todo.empty()) add(plan.compute(take(1).front(), out / "runs"));
  }
}

/// Ranks above 0: ask, run, send the rows, until told to stop. The next batch is asked for
/// as soon as one arrives, so that rank 0 (which answers between its own runs) answers while
/// this rank works: no rank waits for work. Every request gets one answer.
void work_for_rank0(const WingflockMpi& mpi, const SweepPlan& plan, const fs::path& out) {
  const auto next_batch = [&] {
    int source = 0, tag = 0;
    std::size_t size = 0;
    mpi.probe(1, &source, &tag, &size);
    const std::string data = receive(mpi, source, tag, size);
    return std::pair{tag, data};
  };
  mpi.send(0, tag_request, nullptr, 0);
  for (;;) {
    const auto [tag, data] = next_batch();
    if (tag == tag_stop) return;
    mpi.send(0, tag_request, nullptr, 0);
    std::istringstream batch(data);
    for (std::int64_t i; batch >> i;) {
      const std::string row = encode_row(plan.compute(i, out / "runs"));
      mpi.send(0, tag_row, row.data(), row.size());
    }
  }
}

/// A rough time for the runs to do: each scenario x variant's first run stepped briefly.
double estimate_seconds(const SweepPlan& plan, const std::vector<std::int64_t>& todo, unsigned jobs) {
  double per_run_sum = 0.0;
  int probes = 0;
  const auto seeds = static_cast<std::int64_t>(plan.spec().seeds.size());
  const auto points = static_cast<std::int64_t>(plan.points());
  for (std::int64_t first = 0; first < plan.runs(); first += seeds * points) {
    Scenario sc = plan.scenario(first);
    const std::int64_t steps = sc.simulation.steps();
    const std::int64_t probe_steps = std::min<std::int64_t>(steps, 40);
    sc.simulation.duration = static_cast<double>(probe_steps) * sc.simulation.dt;
    RunHooks hooks;
    hooks.keep_series = false;
    hooks.measure_beside = false;
    const auto start = Clock::now();
    (void)simulate(sc, hooks);
    const double s = std::chrono::duration<double>(Clock::now() - start).count();
    per_run_sum += s * static_cast<double>(steps) / static_cast<double>(probe_steps);
    ++probes;
  }
  if (jobs == 0) jobs = std::max(1u, std::thread::hardware_concurrency());
  return per_run_sum / probes * static_cast<double>(todo.size()) / jobs;
}

int sweep(const SweepOptions& options, const WingflockMpi* mpi, int rank);

}  // namespace

int run_sweep(const SweepOptions& options, int argc, char** argv) {
  const WingflockMpi* mpi = nullptr;
  if (under_mpi() && !options.dry_run) {
    mpi = load_mpi();
    if (mpi->init(&argc, &argv) != 0) throw std::runtime_error("MPI_Init failed");
  }
  struct Finalize {
    const WingflockMpi* mpi;
    ~Finalize() {
      if (mpi) mpi->finalize();
    }
  } finalize{mpi};
  const int rank = mpi ? mpi->rank() : 0;

  if (mpi) {
    // A failure on one rank must end them all: the others would wait for it for ever.
    try {
      return sweep(options, mpi, rank);
    } catch (const ScenarioFileError& e) {
      fmt::print(stderr, "error: rank {}: {}\n", rank, e.what());
      mpi->abort(exit_missing);
    } catch (const ScenarioError& e) {
      fmt::print(stderr, "error: rank {}: {}\n", rank, e.what());
      mpi->abort(exit_data);
    } catch (const OutputError& e) {
      fmt::print(stderr, "error: rank {}: {}\n", rank, e.what());
      mpi->abort(exit_io);
    } catch (const std::exception& e) {
      fmt::print(stderr, "error: rank {}: {}\n", rank, e.what());
      mpi->abort(exit_internal);
    }
  }
  return sweep(options, nullptr, 0);
}

namespace {

int sweep(const SweepOptions& options, const WingflockMpi* mpi, int rank) {
  const SweepPlan plan(load_sweep_file(options.file));
  const fs::path out = options.out.empty() ? fs::path("runs") / ("sweep-" + plan.spec().name) : fs::path(options.out);
  if (rank > 0) {
    work_for_rank0(*mpi, plan, out);
    return exit_ok;
  }

  if (options.dry_run) {
    std::error_code ec;
    std::vector<SweepPlan::Row> done;
    if (fs::exists(out / "sweep.yaml", ec)) done = RowLog::read(out / RowLog::name);
    const std::vector<std::int64_t> todo = missing_runs(plan, done);
    fmt::print("{}: {} runs ({} scenario(s) x {} law(s) x {} point(s) x {} seed(s)); {} to run\n",
               options.file, plan.runs(), plan.spec().scenarios.size(), plan.variants().size(),
               plan.points(), plan.spec().seeds.size(), todo.size());
    const unsigned jobs = options.jobs;
    fmt::print("about {:.0f} s on {} thread(s) (from a probe of each scenario and law)\n",
               estimate_seconds(plan, todo, jobs), jobs == 0 ? std::thread::hardware_concurrency() : jobs);
    return exit_ok;
  }

  const FolderState state = prepare_folder(out, plan.spec(), options.resume);
  if (state == FolderState::complete) {
    fmt::print(stderr, "error: {}: the sweep is complete (results.csv); nothing to run\n", out.string());
    if (mpi) {
      for (int r = 1; r < mpi->size(); ++r) {
        int source = 0, tag = 0;
        std::size_t size = 0;
        mpi->probe(1, &source, &tag, &size);
        (void)receive(*mpi, source, tag, size);
        mpi->send(source, tag_stop, nullptr, 0);
      }
    }
    return exit_finished;
  }
  std::vector<SweepPlan::Row> rows = RowLog::read(out / RowLog::name);
  const std::vector<std::int64_t> todo = missing_runs(plan, rows);
  {
    RowLog log(out / RowLog::name);
    if (mpi) {
      coordinate(*mpi, plan, todo, out, log, rows);
    } else {
      run_locally(plan, todo, options.jobs, out, log, rows);
    }
  }
  write_tables(out, plan, rows);
  fmt::print("{}: {} runs{} -> {}/results.csv, results.h5, cells.csv, cells.md\n", options.file,
             plan.runs(), state == FolderState::partial ? fmt::format(" ({} resumed)", todo.size()) : "",
             out.string());
  return exit_ok;
}

}  // namespace

}  // namespace wingflock::cli
