// Crash-safe file replacement for checkpoints: write a temporary file beside the target, fsync
// it, rename it over the target, fsync the directory. Readers see the old file or the new one.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace foresight {

/// Throws std::runtime_error (errno text) on failure, after removing the temporary file.
/// `before_rename` runs after the data is durable and before the rename (tests inject failures
/// there by throwing).
void write_file_atomic(const std::string& path, const void* data, size_t size,
                       const std::function<void()>& before_rename = {});
/// write_file_atomic of a text.
void write_text_atomic(const std::string& path, const std::string& text);

/// A result file that is whole or absent (issue 12, "no result lost"): write into stream(),
/// then commit() writes it to a temporary beside `path` and renames it into place; any failure
/// (a full disk, an unwritable folder) throws std::runtime_error naming `path`. Not committed: no
/// file.
class AtomicOutput {
 public:
  explicit AtomicOutput(std::string path) : path_(std::move(path)) {}
  std::ostream& stream() { return text_; }
  void commit();
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  std::ostringstream text_;
};

/// A temporary name beside `path` that keeps its extension ("out/a.mp4" -> "out/a.tmp.PID.N.mp4"),
/// for writers that choose their format by extension (OpenCV).
std::string temporary_beside(const std::string& path);
/// Renames `tmp` onto `path` (and syncs the folder); throws naming `path`, removing `tmp`.
void commit_temporary(const std::string& tmp, const std::string& path);

/// Whole file; throws std::runtime_error if it cannot be read.
std::vector<uint8_t> read_file(const std::string& path);

/// Another process holds the lock (its text names it).
class LockHeld : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// One writer per directory: an exclusive flock on DIR/.lock (created with the directory), held
/// while this object lives and released by the kernel when the process dies (kill -9 included).
/// The file holds "host pid" of the holder so that the refusal names it.
class DirectoryLock {
 public:
  /// Throws LockHeld if another process holds it, std::runtime_error if the file cannot be made.
  DirectoryLock(const std::string& dir, const std::string& holder);
  ~DirectoryLock();
  DirectoryLock(const DirectoryLock&) = delete;
  DirectoryLock& operator=(const DirectoryLock&) = delete;
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  int fd_ = -1;
};

}  // namespace foresight
