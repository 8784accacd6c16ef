// Shared helpers of the libFuzzer targets (docs/fuzzing.md): a byte reader for structured inputs,
// the rule for which exceptions count as a clean rejection, scratch files. DDS samples: fuzz_dds.hpp.
#pragma once

#include <unistd.h>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <memory>
#include <new>
#include <stdexcept>
#include <string>
#include <vector>

namespace foresight::fuzz {

/// Reads little-endian fields off the fuzz input; past the end it returns zeros (never throws).
class Bytes {
 public:
  Bytes(const uint8_t* data, size_t size) : p_(data), n_(size) {}
  template <typename T>
  T get() {
    T v{};
    if (n_ - at_ >= sizeof(T)) {
      std::memcpy(&v, p_ + at_, sizeof(T));
      at_ += sizeof(T);
    } else {
      at_ = n_;
    }
    return v;
  }
  /// Up to `bytes` bytes (fewer at the end).
  std::vector<uint8_t> take(size_t bytes) {
    const size_t k = std::min(bytes, n_ - at_);
    std::vector<uint8_t> out(p_ + at_, p_ + at_ + k);
    at_ += k;
    return out;
  }
  std::vector<uint8_t> rest() { return take(n_ - at_); }
  bool empty() const { return at_ >= n_; }
  size_t left() const { return n_ - at_; }

 private:
  const uint8_t* p_;
  size_t n_;
  size_t at_ = 0;
};

/// Runs `f`; an exception derived from std::exception is the parser's clean rejection of a bad
/// input, except an allocation failure (std::bad_alloc, std::length_error): an input must not
/// make the process ask for unbounded memory, so those abort (the fuzzer reports a crash).
template <typename F>
void expect_clean(F&& f) {
  try {
    f();
  } catch (const std::bad_alloc& e) {
    std::fprintf(stderr, "fuzz: unbounded allocation: %s\n", e.what());
    std::abort();
  } catch (const std::length_error& e) {
    std::fprintf(stderr, "fuzz: unbounded allocation: %s\n", e.what());
    std::abort();
  } catch (const std::exception&) {
    // rejected: fine
  }
}

/// Writes `data` to `path` (a scratch file of the target: the parsers under test read files).
inline void write_file(const std::string& path, const uint8_t* data, size_t size) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr) std::abort();
  if (size > 0 && std::fwrite(data, 1, size, f) != size) std::abort();
  std::fclose(f);
}

inline std::vector<std::string>& scratch_paths() {
  static std::vector<std::string> paths;
  return paths;
}

/// A scratch file name of this process under $TMPDIR (or /tmp), removed at exit.
inline std::string scratch_path(const std::string& name) {
  const char* tmp = std::getenv("TMPDIR");
  const std::string path = std::string(tmp != nullptr && *tmp != 0 ? tmp : "/tmp") + "/foresight-fuzz-" +
                           std::to_string(getpid()) + "-" + name;
  if (scratch_paths().empty()) std::atexit([] {
      for (const auto& p : scratch_paths()) std::remove(p.c_str());
    });
  scratch_paths().push_back(path);
  return path;
}

/// Silences the project's log (FORESIGHT_LOG) unless the caller set it.
inline void quiet_log() { setenv("FORESIGHT_LOG", "error", 0); }

}  // namespace foresight::fuzz
