// Crash-safe file replacement for checkpoints: write a temporary file beside the target, fsync
// it, rename it over the target, fsync the directory. Readers see the old file or the new one.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace foresight {

/// Throws std::runtime_error (errno text) on failure, after removing the temporary file.
/// `before_rename` runs after the data is durable and before the rename (tests inject failures
/// there by throwing).
void write_file_atomic(const std::string& path, const void* data, size_t size,
                       const std::function<void()>& before_rename = {});
/// Whole file; throws std::runtime_error if it cannot be read.
std::vector<uint8_t> read_file(const std::string& path);

}  // namespace foresight
