#pragma once
// Internal: a text file written whole or not at all. It is written to `<path>.partial` and
// renamed to `<path>` by close(), so a reader never sees a half-written file under its real
// name; a run killed midway leaves only `.partial` files.

#include <fmt/format.h>

#include <fcntl.h>
#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

namespace wingflock::detail {

/// A file could not be written; what() names it. (run_folder turns it into OutputError.)
class WriteError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Asks the kernel to put a file's data on the disk (fsync), so that a crash after a later
/// rename cannot leave the new name on a file whose data was lost.
inline void sync_to_disk(const std::filesystem::path& path) {
  const int fd = ::open(path.c_str(), O_RDONLY);
  if (fd < 0) throw WriteError(fmt::format("{}: cannot open to sync", path.string()));
  const int synced = ::fsync(fd);
  ::close(fd);
  if (synced != 0) throw WriteError(fmt::format("{}: cannot sync to the disk", path.string()));
}

class TextFile {
 public:
  explicit TextFile(std::filesystem::path path)
      : path_(std::move(path)), partial_(path_.string() + ".partial"), out_(partial_, std::ios::binary) {
    if (!out_) fail("cannot create the file");
  }
  /// Goes on with `<path>.partial` from its first `keep` bytes (a resumed run's file as its
  /// checkpoint left it): the rest is cut off, and what is written comes after.
  TextFile(std::filesystem::path path, std::uintmax_t keep)
      : path_(std::move(path)), partial_(path_.string() + ".partial") {
    std::error_code ec;
    std::filesystem::resize_file(partial_, keep, ec);
    if (ec) fail("cannot cut the file back to its checkpoint: " + ec.message());
    out_.open(partial_, std::ios::binary | std::ios::app);
    if (!out_) fail("cannot open the file");
    written_ = keep;
  }
  TextFile(const TextFile&) = delete;
  TextFile& operator=(const TextFile&) = delete;

  fmt::memory_buffer& buffer() { return buffer_; }

  /// Writes the buffer out once it has grown past a few megabytes.
  void flush_if_large() {
    if (buffer_.size() > (4u << 20)) flush();
  }
  void flush() {
    out_.write(buffer_.data(), static_cast<std::streamsize>(buffer_.size()));
    written_ += buffer_.size();
    buffer_.clear();
    out_.flush();
    if (!out_) fail("write failed (is the disk full?)");
  }
  /// Flushes and puts what was written on the disk; returns the file's size [bytes].
  std::uintmax_t sync() {
    flush();
    sync_to_disk(partial_);
    return written_;
  }
  /// Flushes, closes and renames the file to its real name.
  void close() {
    flush();
    out_.close();
    if (!out_) fail("write failed (is the disk full?)");
    std::error_code ec;
    std::filesystem::rename(partial_, path_, ec);
    if (ec) fail("cannot rename " + partial_.filename().string() + ": " + ec.message());
  }

 private:
  [[noreturn]] void fail(const std::string& what) const {
    throw WriteError(fmt::format("{}: {}", path_.string(), what));
  }

  std::filesystem::path path_;
  std::filesystem::path partial_;
  std::ofstream out_;
  fmt::memory_buffer buffer_;
  std::uintmax_t written_ = 0;  ///< bytes in the file, the buffer's aside
};

/// Writes a whole text file through TextFile.
inline void write_text_file(const std::filesystem::path& path, const std::string& text) {
  TextFile file(path);
  file.buffer().append(text.data(), text.data() + text.size());
  file.close();
}

}  // namespace wingflock::detail
