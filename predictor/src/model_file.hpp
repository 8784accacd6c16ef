// Internal: the predictor's model files (HPN, LSTM/AE), a libtorch archive PATH beside its
// PATH.json metadata. Both are written whole or not at all (a temporary renamed into place), and
// the metadata carries the archive's size and XXH3-64 so that a damaged archive is refused at load
// naming the file, instead of loading and changing the predictions (issue 12, item 12).
#pragma once

#include <torch/serialize/archive.h>

#include <nlohmann/json.hpp>

#include <string>

namespace foresight::predictor {

/// Saves `archive` to `path` atomically; returns {"weights_bytes", "weights_xxh3"} for the metadata.
nlohmann::json save_archive(torch::serialize::OutputArchive& archive, const std::string& path);
/// Writes `meta` to PATH.json atomically.
void save_model_meta(const nlohmann::json& meta, const std::string& path);
/// Checks the archive at `path` against `meta`'s size and checksum (a file from before the
/// checksums has neither: accepted); throws std::runtime_error naming the file if they differ.
void check_archive(const nlohmann::json& meta, const std::string& path);

}  // namespace foresight::predictor
