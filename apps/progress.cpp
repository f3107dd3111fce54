#include "cli.hpp"

#include <fmt/format.h>

#include <unistd.h>

#include <cstdio>

namespace wingflock::cli {

Progress::Progress(std::string unit)
    : unit_(std::move(unit)),
      enabled_(isatty(STDERR_FILENO) != 0),
      start_(std::chrono::steady_clock::now()) {}

void Progress::operator()(std::int64_t done, std::int64_t total) {
  if (!enabled_ || done <= 0) return;
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  if (elapsed < 1.0) return;
  shown_ = true;
  const double left = elapsed * static_cast<double>(total - done) / static_cast<double>(done);
  fmt::print(stderr, "\r  {} {}/{} ({:.0f}%), {:.1f} s elapsed, ~{:.1f} s left   ", unit_, done,
             total, 100.0 * static_cast<double>(done) / static_cast<double>(total), elapsed, left);
  std::fflush(stderr);
}

Progress::~Progress() {
  if (shown_) fmt::print(stderr, "\n");
}

}  // namespace wingflock::cli
