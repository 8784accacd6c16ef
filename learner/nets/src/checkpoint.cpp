#include "foresight/nets/checkpoint.hpp"

#include "foresight/common/atomic_file.hpp"
#include "foresight/common/checksum.hpp"
#include "foresight/common/config.hpp"
#include "foresight/common/log.hpp"
#include "foresight/nets/weights.hpp"

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <filesystem>

namespace foresight::nets {
namespace {

namespace fs = std::filesystem;

constexpr char kCheckpointMagic[8] = {'F', 'S', 'C', 'K', 'P', 'T', '0', '1'};

void put_block(std::vector<uint8_t>& out, const void* data, uint64_t size) {
  uint8_t length[sizeof(uint64_t)];
  std::memcpy(length, &size, sizeof(uint64_t));
  out.insert(out.end(), length, length + sizeof(uint64_t));
  const auto* p = static_cast<const uint8_t*>(data);
  out.insert(out.end(), p, p + size);
}

/// The checksum of a data file with the algorithm its metadata names.
std::string file_checksum(const std::string& algorithm, const std::vector<uint8_t>& bytes) {
  if (algorithm == "xxh3_64") return hex64(xxh3_64(bytes.data(), bytes.size()));
  if (algorithm == "fnv1a64") return hex64(fnv1a64(bytes.data(), bytes.size()));
  throw std::runtime_error("unknown checksum_algorithm '" + algorithm + "'");
}

/// The update count of a metadata file named vfn-<12 digits>.json exactly, or -1 (temporary
/// files have a .tmp.* suffix and do not match).
int64_t updates_of_name(const std::string& name) {
  long long updates = -1;
  char tail[8] = {0};
  if (name.size() == 21 && std::sscanf(name.c_str(), "vfn-%12lld.%5s", &updates, tail) == 2 &&
      std::strcmp(tail, "json") == 0 && updates >= 0)
    return updates;
  return -1;
}

/// meta[key] as a non-negative integer, or a runtime_error naming the key.
int64_t checked_count(const nlohmann::json& meta, const char* key) {
  const auto it = meta.find(key);
  if (it == meta.end()) throw std::runtime_error(std::string("no '") + key + "'");
  if (!it->is_number_integer() || it->get<int64_t>() < 0)
    throw std::runtime_error(std::string("'") + key + "' must be a non-negative integer, got " + it->dump());
  return it->get<int64_t>();
}

/// The record's own values, checked before anything of the checkpoint is used (issue 12, items 6
/// and 11): updates equal to the file name's, target_version in [0, updates], skipped_updates and
/// the run's metrics (version, phase, transitions) non-negative integers.
void check_record(const nlohmann::json& meta, const std::string& json_path) {
  const int64_t updates = checked_count(meta, "updates");
  const int64_t named = updates_of_name(fs::path(json_path).filename().string());
  if (named >= 0 && updates != named)
    throw std::runtime_error("'updates' " + std::to_string(updates) + " differs from the file name's " +
                             std::to_string(named));
  if (checked_count(meta, "target_version") > updates) throw std::runtime_error("'target_version' is above 'updates'");
  if (meta.contains("skipped_updates")) checked_count(meta, "skipped_updates");
  if (meta.contains("metrics") && !meta["metrics"].is_null()) {
    const nlohmann::json& m = meta["metrics"];
    if (!m.is_object()) throw std::runtime_error("'metrics' is not an object");
    for (const char* key : {"version", "phase", "transitions"})
      if (m.contains(key)) checked_count(m, key);
  }
}

void check_format(const nlohmann::json& meta) {
  if (meta.at("format").get<int>() != kCheckpointFormat)
    throw std::runtime_error("unsupported checkpoint format " + meta.at("format").dump());
}

/// The data file against its record: size and checksum, with the algorithm the record names.
void check_data(const nlohmann::json& meta, const std::vector<uint8_t>& bytes, const std::string& data_name) {
  const std::string algorithm = meta.value("checksum_algorithm", std::string("fnv1a64"));
  if (bytes.size() != meta.at("checkpoint_bytes").get<uint64_t>() ||
      file_checksum(algorithm, bytes) != meta.at("checkpoint_checksum").get<std::string>())
    throw std::runtime_error("checksum mismatch in " + data_name);
}

/// The data file first, then the record that names it (the commit record), each atomically.
void write_data_then_record(const fs::path& ckpt, const fs::path& meta_path, const std::vector<uint8_t>& bytes,
                            const std::string& text) {
  write_file_atomic(ckpt.string(), bytes.data(), bytes.size());
  try {
    write_file_atomic(meta_path.string(), text.data(), text.size());
  } catch (...) {
    std::error_code ec;
    fs::remove(ckpt, ec);
    throw;
  }
}

void create_checkpoint_dir(const std::string& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw std::runtime_error("cannot create checkpoint directory " + dir + ": " + ec.message());
}

/// A record's text as CheckpointFiles (no data), checked; `source` names it in errors.
CheckpointFiles record_of(std::string text, const std::string& source) {
  CheckpointFiles f;
  f.json_path = source;
  f.record = std::move(text);
  f.meta = parse_json_bounded(f.record, source);
  try {
    check_format(f.meta);
    check_record(f.meta, source);
    f.updates = f.meta.at("updates").get<int64_t>();
    if (!f.meta.at("checkpoint_file").is_string()) throw std::runtime_error("'checkpoint_file' is not a string");
    f.meta.at("checkpoint_bytes").get<uint64_t>();
    f.meta.at("checkpoint_checksum").get<std::string>();
    const auto m = f.meta.find("metrics");
    if (m != f.meta.end() && m->is_object() && m->contains("version")) f.version = (*m)["version"].get<int64_t>();
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(source + ": " + e.what());
  } catch (const std::runtime_error& e) {
    throw std::runtime_error(source + ": " + e.what());
  }
  return f;
}

}  // namespace

std::string checkpoint_stem(int64_t updates) {
  char name[40];
  std::snprintf(name, sizeof(name), "vfn-%012lld", static_cast<long long>(updates));
  return name;
}

std::vector<std::pair<int64_t, std::string>> list_checkpoints(const std::string& dir) {
  std::vector<std::pair<int64_t, std::string>> found;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return found;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    if (!entry.is_regular_file(ec)) continue;
    const int64_t updates = updates_of_name(entry.path().filename().string());
    if (updates >= 0) found.emplace_back(updates, entry.path().string());
  }
  std::sort(found.begin(), found.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
  return found;
}

nlohmann::json shape_json(const NetworkShape& s) {
  nlohmann::json j{{"channels", s.channels}, {"frames", s.frames}, {"height", s.height}, {"width", s.width},
                   {"actions", s.actions}};
  // The VFN's records (written before other networks existed) have no "network": it is implied.
  if (s.trunk != Trunk::kConv3d || s.head != Head::kQ) j["network"] = network_name(s);
  if (s.k_floats > 0) j["k_floats"] = s.k_floats;  // absent: VelocityMaps only (older records)
  return j;
}

std::vector<uint8_t> encode_checkpoint(const CheckpointContents& c) {
  std::vector<uint8_t> bytes(kCheckpointMagic, kCheckpointMagic + sizeof(kCheckpointMagic));
  bytes.reserve(bytes.size() + 3 * sizeof(uint64_t) + c.online.size() + c.target.size() + c.optimizer.size());
  put_block(bytes, c.online.data(), c.online.size());
  put_block(bytes, c.target.data(), c.target.size());
  put_block(bytes, c.optimizer.data(), c.optimizer.size());
  if (!c.hpn.empty() || !c.hpn_state.empty()) {
    put_block(bytes, c.hpn.data(), c.hpn.size());
    put_block(bytes, c.hpn_state.data(), c.hpn_state.size());
  }
  return bytes;
}

CheckpointContents decode_checkpoint(const std::vector<uint8_t>& bytes) {
  if (bytes.size() < sizeof(kCheckpointMagic) || std::memcmp(bytes.data(), kCheckpointMagic, 8) != 0)
    throw std::runtime_error("not a checkpoint file (bad magic)");
  size_t at = sizeof(kCheckpointMagic);
  auto block = [&](const char* what) {
    uint64_t n;
    if (bytes.size() - at < sizeof(uint64_t)) throw std::runtime_error(std::string("checkpoint truncated at ") + what);
    std::memcpy(&n, bytes.data() + at, sizeof(uint64_t));
    at += sizeof(uint64_t);
    if (n > bytes.size() - at) throw std::runtime_error(std::string("checkpoint truncated in ") + what);
    const uint8_t* p = bytes.data() + at;
    at += n;
    return std::make_pair(p, static_cast<size_t>(n));
  };
  CheckpointContents c;
  auto [po, no] = block("online weights");
  c.online.assign(po, po + no);
  auto [pt, nt] = block("target weights");
  c.target.assign(pt, pt + nt);
  auto [pa, na] = block("optimizer state");
  c.optimizer.assign(reinterpret_cast<const char*>(pa), na);
  if (at != bytes.size()) {  // VFN+P: the HPN's two blocks
    auto [ph, nh] = block("HPN weights");
    c.hpn.assign(ph, ph + nh);
    auto [ps, ns] = block("HPN state");
    c.hpn_state.assign(reinterpret_cast<const char*>(ps), ns);
  }
  if (at != bytes.size()) throw std::runtime_error("checkpoint has trailing bytes");
  return c;
}

std::string write_checkpoint(const std::string& dir, int64_t updates, const CheckpointContents& contents,
                             nlohmann::json meta) {
  create_checkpoint_dir(dir);
  const std::vector<uint8_t> bytes = encode_checkpoint(contents);
  const std::string stem = checkpoint_stem(updates);
  const fs::path ckpt = fs::path(dir) / (stem + ".ckpt");
  const fs::path meta_path = fs::path(dir) / (stem + ".json");
  meta["checkpoint_file"] = ckpt.filename().string();
  meta["checkpoint_bytes"] = bytes.size();
  meta["checkpoint_checksum"] = hex64(xxh3_64(bytes.data(), bytes.size()));
  meta["checksum_algorithm"] = "xxh3_64";
  write_data_then_record(ckpt, meta_path, bytes, meta.dump(2) + "\n");
  return meta_path.string();
}

CheckpointFiles read_checkpoint_record(const std::string& json_path) {
  const std::vector<uint8_t> text = read_file(json_path);
  return record_of(std::string(text.begin(), text.end()), json_path);
}

CheckpointFiles read_checkpoint_files(const std::string& json_path) {
  CheckpointFiles f = read_checkpoint_record(json_path);
  const fs::path data_path = fs::path(json_path).parent_path() / f.meta.at("checkpoint_file").get<std::string>();
  f.data = read_file(data_path.string());
  check_data(f.meta, f.data, data_path.string());
  return f;
}

CheckpointFiles check_checkpoint_files(const std::string& record, std::vector<uint8_t> data) {
  CheckpointFiles f = record_of(record, "the checkpoint record");
  const std::string expected = checkpoint_stem(f.updates) + ".ckpt";
  if (f.meta.at("checkpoint_file").get<std::string>() != expected)
    throw std::runtime_error("the checkpoint record names data file '" + f.meta.at("checkpoint_file").get<std::string>() +
                             "', not " + expected);
  check_data(f.meta, data, expected);
  f.data = std::move(data);
  return f;
}

void verify_checkpoint_files(const CheckpointFiles& f, const NetworkShape& shape, bool need_hpn) {
  if (!f.meta.contains("shape") || f.meta.at("shape") != shape_json(shape))
    throw CheckpointShapeMismatch("the checkpoint is for network shape " + (f.meta.contains("shape") ? f.meta.at("shape").dump() : "(none)") +
                                  ", this network has " + shape_json(shape).dump());
  const CheckpointContents c = decode_checkpoint(f.data);
  parse_weights(c.online);  // a whole, checksummed blob or an error here
  if (need_hpn) {
    if (c.hpn.empty()) throw std::runtime_error("it holds no HPN (trained without prediction)");
    parse_weights(c.hpn);
  }
}

std::string write_checkpoint_files(const std::string& dir, const CheckpointFiles& f) {
  create_checkpoint_dir(dir);
  const std::string stem = checkpoint_stem(f.updates);
  const fs::path meta_path = fs::path(dir) / (stem + ".json");
  write_data_then_record(fs::path(dir) / (stem + ".ckpt"), meta_path, f.data, f.record);
  return meta_path.string();
}

Checkpoint read_checkpoint(const std::string& json_path, const NetworkShape& shape) {
  Checkpoint c;
  c.json_path = json_path;
  const std::vector<uint8_t> meta_bytes = read_file(json_path);
  c.meta = parse_json_bounded(std::string(meta_bytes.begin(), meta_bytes.end()), json_path);
  const nlohmann::json& meta = c.meta;
  check_format(meta);
  if (meta.at("shape") != shape_json(shape))
    throw CheckpointShapeMismatch("checkpoint " + json_path + " is for network shape " + meta.at("shape").dump() +
                                  ", this network has " + shape_json(shape).dump());
  check_record(meta, json_path);
  const fs::path data_path = fs::path(json_path).parent_path() / meta.at("checkpoint_file").get<std::string>();
  const std::vector<uint8_t> bytes = read_file(data_path.string());
  check_data(meta, bytes, data_path.string());
  c.contents = decode_checkpoint(bytes);
  return c;
}

bool load_checkpoint_weights(const std::string& dir, int64_t updates, const NetworkShape& shape,
                             std::vector<uint8_t>* online_weights, nlohmann::json* metadata,
                             std::vector<uint8_t>* hpn_weights) {
  for (const auto& [u, json_path] : list_checkpoints(dir)) {
    if (updates >= 0 && u != updates) continue;
    try {
      Checkpoint c = read_checkpoint(json_path, shape);
      parse_weights(c.contents.online);  // a whole, checksummed blob or an error here
      if (hpn_weights != nullptr) {
        if (c.contents.hpn.empty()) throw std::runtime_error("it holds no HPN (trained without prediction)");
        parse_weights(c.contents.hpn);
        *hpn_weights = std::move(c.contents.hpn);
      }
      *online_weights = std::move(c.contents.online);
      if (metadata != nullptr) *metadata = std::move(c.meta);
      return true;
    } catch (const CheckpointShapeMismatch&) {
      throw;
    } catch (const std::exception& e) {
      log::error("checkpoint ", json_path, " is unusable: ", e.what(),
                 updates >= 0 ? "" : "; trying the previous one");
    }
  }
  return false;
}

const nlohmann::json& checkpoint_metrics(const nlohmann::json& metadata) {
  return metadata.contains("metrics") ? metadata["metrics"] : metadata;
}

}  // namespace foresight::nets
