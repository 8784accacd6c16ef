#include "model_file.hpp"

#include "foresight/common/atomic_file.hpp"
#include "foresight/common/checksum.hpp"

#include <cstdio>
#include <sstream>
#include <stdexcept>

namespace foresight::predictor {
namespace {
std::string hex(uint64_t v) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(v));
  return buf;
}
}  // namespace

nlohmann::json save_archive(torch::serialize::OutputArchive& archive, const std::string& path) {
  std::ostringstream bytes;
  archive.save_to(bytes);
  const std::string data = bytes.str();
  write_file_atomic(path, data.data(), data.size());
  return {{"weights_bytes", data.size()}, {"weights_xxh3", hex(xxh3_64(data.data(), data.size()))}};
}

void save_model_meta(const nlohmann::json& meta, const std::string& path) {
  write_text_atomic(path + ".json", meta.dump(1) + "\n");
}

void check_archive(const nlohmann::json& meta, const std::string& path) {
  if (!meta.contains("weights_xxh3") && !meta.contains("weights_bytes")) return;  // before the checksums
  const std::vector<uint8_t> data = read_file(path);
  const bool size_ok = meta.contains("weights_bytes") && meta["weights_bytes"].is_number_unsigned() &&
                       meta["weights_bytes"].get<uint64_t>() == data.size();
  const bool sum_ok = meta.contains("weights_xxh3") && meta["weights_xxh3"].is_string() &&
                      meta["weights_xxh3"].get<std::string>() == hex(xxh3_64(data.data(), data.size()));
  if (!size_ok || !sum_ok)
    throw std::runtime_error(path + ": the model weights do not match " + path + ".json (" + std::to_string(data.size()) +
                             " bytes, checksum " + hex(xxh3_64(data.data(), data.size())) + "; the record says " +
                             meta.value("weights_bytes", nlohmann::json()).dump() + " bytes, " +
                             meta.value("weights_xxh3", nlohmann::json()).dump() + "): a damaged or replaced file");
}

}  // namespace foresight::predictor
