// Fuzz target: a checkpoint's metadata record (the .json that commits a .ckpt; read by the
// learner on resume, the evaluator and foresight-eval --checkpoint-dir). The input is written as
// <dir>/vfn-000000000010.json beside a valid vfn-000000000010.ckpt, then read_checkpoint (format,
// shape, check_record's values, size and checksum of the data file, the container) and
// load_checkpoint_weights (the newest-first search with the weight blobs checked) read it. The
// same bytes also go to decode_checkpoint as a .ckpt container, and through a pull's checks
// (check_checkpoint_files and verify_checkpoint_files) as a record and as a data file.
// FORESIGHT_FUZZ_WRITE_SEEDS=DIR: writes the valid record and container to DIR and exits.
#include "fuzz_util.hpp"

#include "foresight/common/atomic_file.hpp"
#include "foresight/common/checksum.hpp"
#include "foresight/nets/checkpoint.hpp"
#include "foresight/nets/weights.hpp"

#include <filesystem>
#include <string>

namespace {
namespace fs = std::filesystem;
const foresight::nets::NetworkShape kShape{1, 3, 8, 8, 5};
std::string dir, json_path;
nlohmann::json valid_record;       ///< the valid record, parsed
std::vector<uint8_t> valid_data;   ///< the valid container's bytes

std::vector<uint8_t> small_blob(int64_t version) {
  const float w[6] = {0.5f, -1.0f, 2.0f, 0.0f, 1e-3f, 3.0f};
  foresight::nets::WeightsWriter writer(version, 2);
  writer.add("fc.weight", {2, 2}, w);
  writer.add("fc.bias", {2}, w + 4);
  return writer.finish();
}
}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  using namespace foresight;
  fuzz::quiet_log();
  dir = fuzz::scratch_path("checkpoints");
  fs::remove_all(dir);
  nets::CheckpointContents contents;
  contents.online = small_blob(10);
  contents.target = small_blob(8);
  contents.optimizer = "adam state";
  nlohmann::json meta{{"format", nets::kCheckpointFormat}, {"shape", nets::shape_json(kShape)},
                      {"updates", 10},
                      {"target_version", 8},
                      {"skipped_updates", 0},
                      {"versions", {{"online", 10}, {"target", 8}}},
                      {"metrics", {{"version", 10}, {"phase", 1}, {"transitions", 1234}, {"crash_percent", 12.5}}}};
  json_path = nets::write_checkpoint(dir, 10, contents, meta);
  const std::vector<uint8_t> record_text = read_file(json_path);
  valid_record = nlohmann::json::parse(record_text.begin(), record_text.end());
  valid_data = read_file((fs::path(dir) / "vfn-000000000010.ckpt").string());
  if (const char* seeds = std::getenv("FORESIGHT_FUZZ_WRITE_SEEDS")) {
    fs::create_directories(seeds);
    fs::copy_file(json_path, fs::path(seeds) / "record.json", fs::copy_options::overwrite_existing);
    fs::copy_file(fs::path(dir) / "vfn-000000000010.ckpt", fs::path(seeds) / "container.ckpt",
                  fs::copy_options::overwrite_existing);
    // a VFN+P record: the HPN's two blocks in the container
    contents.hpn = small_blob(3);
    contents.hpn_state = "hpn state";
    const std::string p = nets::write_checkpoint(dir + "-p", 10, contents, meta);
    fs::copy_file(fs::path(dir + "-p") / "vfn-000000000010.ckpt", fs::path(seeds) / "container-hpn.ckpt",
                  fs::copy_options::overwrite_existing);
    fs::remove_all(dir + "-p");
    fs::remove_all(dir);
    std::exit(0);
  }
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace foresight;
  fuzz::write_file(json_path, data, size);
  fuzz::expect_clean([&] { (void)nets::read_checkpoint(json_path, kShape); });
  fuzz::expect_clean([&] {
    std::vector<uint8_t> online, hpn;
    nlohmann::json meta;
    (void)nets::load_checkpoint_weights(dir, -1, kShape, &online, &meta);
    (void)nets::load_checkpoint_weights(dir, 10, kShape, &online, &meta, &hpn);
  });
  // a pull: the input as the record of the valid container, and as a container under a record
  // made to fit it (check_checkpoint_files, then verify_checkpoint_files before anything is written)
  fuzz::expect_clean([&] {
    const nets::CheckpointFiles f = nets::check_checkpoint_files(std::string(data, data + size), valid_data);
    nets::verify_checkpoint_files(f, kShape, false);
    nets::verify_checkpoint_files(f, kShape, true);
  });
  fuzz::expect_clean([&] {
    nlohmann::json meta = valid_record;
    meta["checkpoint_bytes"] = size;
    meta["checkpoint_checksum"] = nets::hex64(xxh3_64(data, size));
    const nets::CheckpointFiles f = nets::check_checkpoint_files(meta.dump(2), std::vector<uint8_t>(data, data + size));
    nets::verify_checkpoint_files(f, kShape, size % 2 == 0);
  });
  fuzz::expect_clean([&] {
    const nets::CheckpointContents c = nets::decode_checkpoint(std::vector<uint8_t>(data, data + size));
    (void)nets::parse_weights(c.online);
    (void)nets::parse_weights(c.target);
    if (!c.hpn.empty()) (void)nets::parse_weights(c.hpn);
  });
  return 0;
}
