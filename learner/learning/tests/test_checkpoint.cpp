// Checkpoints: round trip with optimizer state, atomic writes, corruption and fallback.
#include "foresight/common/atomic_file.hpp"
#include "foresight/learner/dqn_trainer.hpp"
#include "foresight/nets/checkpoint.hpp"
#include "foresight/nets/weights.hpp"
#include "learner_test_util.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>

using namespace foresight;
using namespace foresight::learner;
using namespace foresight::learner::testing;

namespace {

bool has_temp_files(const TempDir& dir) {
  for (const auto& n : dir.names())
    if (n.find(".tmp.") != std::string::npos) return true;
  return false;
}

void flip_byte(const std::filesystem::path& path, size_t at) {
  std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
  f.seekg(static_cast<std::streamoff>(at));
  char c;
  f.get(c);
  f.seekp(static_cast<std::streamoff>(at));
  f.put(static_cast<char>(c ^ 0x20));
}

DqnTrainer trained(int updates, uint64_t seed = 1) {
  DqnTrainer t(tiny_shape(), DqnConfig{}, "cpu", seed);
  const Batch batch = random_batch(tiny_shape(), 8, 9);
  for (int i = 0; i < updates; ++i) t.update(batch);
  return t;
}

}  // namespace

TEST(Checkpoint, roundTripRestoresWeightsUpdatesAndOptimizerState) {
  // Generate
  TempDir dir("roundtrip");
  DqnConfig config;
  config.target_update = 4;
  DqnTrainer a(tiny_shape(), config, "cpu", 1);
  const Batch batch = random_batch(tiny_shape(), 8, 9);
  for (int i = 0; i < 7; ++i) a.update(batch);
  const std::string path = a.save_checkpoint(dir.str(), {{"episodes", 12}, {"crash_rate", 0.25}});
  EXPECT_TRUE(std::filesystem::exists(path));
  // Check
  DqnTrainer b(tiny_shape(), config, "cpu", 99);
  nlohmann::json meta;
  ASSERT_TRUE(b.load_latest_checkpoint(dir.str(), &meta));
  EXPECT_EQ(b.updates(), 7);
  EXPECT_EQ(b.online_weights(), a.online_weights());
  EXPECT_EQ(b.target_weights(), a.target_weights());
  EXPECT_EQ(meta["updates"], 7);
  EXPECT_EQ(meta["version"], 7);
  EXPECT_EQ(meta["target_version"], 4);
  EXPECT_EQ(meta["metrics"]["episodes"], 12);
  EXPECT_EQ(meta["config_hash"].get<std::string>().size(), 16u);
  EXPECT_EQ(meta["checkpoint_checksum"].get<std::string>().size(), 16u);
  // Adam's moments came back too: the next update is the same on both.
  EXPECT_DOUBLE_EQ(a.update(batch), b.update(batch));
  EXPECT_EQ(a.online_weights(), b.online_weights());
  EXPECT_EQ(a.target_weights(), b.target_weights());  // update 8: both hard-copied
  EXPECT_FALSE(has_temp_files(dir));
}

TEST(Checkpoint, noCheckpointMeansFalse) {
  TempDir dir("none");
  DqnTrainer t(tiny_shape(), DqnConfig{}, "cpu", 1);
  EXPECT_FALSE(t.load_latest_checkpoint(dir.str(), nullptr));
  EXPECT_FALSE(t.load_latest_checkpoint(dir.str() + "/missing", nullptr));
  EXPECT_EQ(t.updates(), 0);
}

TEST(Checkpoint, atomicWriteLeavesNoPartialFileOnFailure) {
  // Generate: a good file, then a replacement that fails just before the rename.
  TempDir dir("atomic");
  const std::string path = (dir.path() / "f.bin").string();
  const std::string old_text = "old contents";
  write_file_atomic(path, old_text.data(), old_text.size());
  const std::string new_text(100000, 'x');
  EXPECT_THROW(write_file_atomic(path, new_text.data(), new_text.size(),
                                 [] { throw std::runtime_error("simulated crash"); }),
               std::runtime_error);
  // Check: the old file intact, no temporary left behind.
  const std::vector<uint8_t> back = read_file(path);
  EXPECT_EQ(std::string(back.begin(), back.end()), old_text);
  EXPECT_FALSE(has_temp_files(dir));
  // A new file that fails never appears.
  const std::string other = (dir.path() / "g.bin").string();
  EXPECT_THROW(write_file_atomic(other, "abc", 3, [] { throw std::runtime_error("simulated crash"); }),
               std::runtime_error);
  EXPECT_FALSE(std::filesystem::exists(other));
  EXPECT_THROW(write_file_atomic((dir.path() / "no/such/dir/h.bin").string(), "abc", 3), std::runtime_error);
}

TEST(Checkpoint, failedSaveLeavesThePreviousCheckpointInCharge) {
  // Generate: a checkpoint at update 2, then a save at update 5 whose metadata cannot be renamed
  // into place (a directory squats on its name).
  TempDir dir("failedsave");
  DqnTrainer t = trained(2);
  t.save_checkpoint(dir.str(), {});
  const Batch batch = random_batch(tiny_shape(), 8, 9);
  for (int i = 0; i < 3; ++i) t.update(batch);
  std::filesystem::create_directories(dir.path() / "vfn-000000000005.json");
  EXPECT_THROW(t.save_checkpoint(dir.str(), {}), std::runtime_error);
  // Check: no data file or temporary of the failed save; the earlier checkpoint loads.
  EXPECT_FALSE(std::filesystem::exists(dir.path() / "vfn-000000000005.ckpt"));
  EXPECT_FALSE(has_temp_files(dir));
  DqnTrainer fresh(tiny_shape(), DqnConfig{}, "cpu", 3);
  ASSERT_TRUE(fresh.load_latest_checkpoint(dir.str(), nullptr));
  EXPECT_EQ(fresh.updates(), 2);
}

TEST(Checkpoint, corruptedLatestIsDetectedAndThePreviousOneUsed) {
  // Generate: checkpoints at updates 3 and 6; corrupt 6's data file, then 3's metadata.
  TempDir dir("corrupt");
  DqnTrainer t = trained(3);
  const std::vector<uint8_t> at3 = t.online_weights();
  t.save_checkpoint(dir.str(), {});
  const Batch batch = random_batch(tiny_shape(), 8, 9);
  for (int i = 0; i < 3; ++i) t.update(batch);
  t.save_checkpoint(dir.str(), {});
  flip_byte(dir.path() / "vfn-000000000006.ckpt", 300);
  // Check
  DqnTrainer fresh(tiny_shape(), DqnConfig{}, "cpu", 3);
  nlohmann::json meta;
  ASSERT_TRUE(fresh.load_latest_checkpoint(dir.str(), &meta));
  EXPECT_EQ(fresh.updates(), 3);
  EXPECT_EQ(meta["updates"], 3);
  EXPECT_EQ(fresh.online_weights(), at3);
  // Truncated metadata of the only remaining good checkpoint: nothing usable.
  std::filesystem::resize_file(dir.path() / "vfn-000000000003.json", 10);
  DqnTrainer none(tiny_shape(), DqnConfig{}, "cpu", 4);
  EXPECT_FALSE(none.load_latest_checkpoint(dir.str(), nullptr));
  EXPECT_EQ(none.updates(), 0);
}

TEST(Checkpoint, checkpointOfAnotherShapeIsAnError) {
  TempDir dir("shape");
  trained(1).save_checkpoint(dir.str(), {});
  DqnTrainer other(tiny_shape(3), DqnConfig{}, "cpu", 1);
  EXPECT_THROW(other.load_latest_checkpoint(dir.str(), nullptr), std::runtime_error);
}

TEST(Checkpoint, keepsOnlyTheNewestCheckpoints) {
  TempDir dir("retention");
  DqnConfig config;
  config.keep_checkpoints = 2;
  DqnTrainer t(tiny_shape(), config, "cpu", 1);
  const Batch batch = random_batch(tiny_shape(), 8, 9);
  for (int k = 0; k < 4; ++k) {
    t.update(batch);
    t.save_checkpoint(dir.str(), {{"k", k}});
  }
  std::vector<std::string> names = dir.names();
  std::sort(names.begin(), names.end());
  EXPECT_EQ(names, (std::vector<std::string>{"vfn-000000000003.ckpt", "vfn-000000000003.json",
                                             "vfn-000000000004.ckpt", "vfn-000000000004.json"}));
}

TEST(Checkpoint, retentionNeverDeletesTheCheckpointJustWritten) {
  // issue 12, item 2: with keep_checkpoints corrupt checkpoints of higher update numbers in the
  // directory, each new checkpoint was written and deleted at once, leaving none valid.
  TempDir dir("retention_high");
  DqnConfig config;
  config.keep_checkpoints = 2;
  for (int64_t u : {900000, 900001, 900002}) {
    std::ofstream(dir.path() / (nets::checkpoint_stem(u) + ".json")) << "not json";
  }
  DqnTrainer t(tiny_shape(), config, "cpu", 1);
  const Batch batch = random_batch(tiny_shape(), 8, 9);
  for (int k = 0; k < 3; ++k) {
    t.update(batch);
    t.save_checkpoint(dir.str(), {{"k", k}});
  }
  DqnTrainer resumed(tiny_shape(), config, "cpu", 2);
  ASSERT_TRUE(resumed.load_latest_checkpoint(dir.str(), nullptr)) << "no valid checkpoint left";
  EXPECT_EQ(resumed.updates(), 3);
  const auto names = dir.names();
  EXPECT_EQ(std::count(names.begin(), names.end(), "vfn-000000000001.json"), 0) << "the oldest of this run is dropped";
  EXPECT_EQ(std::count(names.begin(), names.end(), "vfn-000000000002.json"), 1);
  EXPECT_EQ(std::count(names.begin(), names.end(), "vfn-000000900002.json"), 1) << "other files are left alone";
}

TEST(Checkpoint, aRecordWithAMissingOrImpossibleValueIsUnusableAsAWhole) {
  // issue 12, items 6 and 11: no target_version, updates edited to 999999, a negative or string
  // version: the record is unusable, nothing of it is applied, the previous checkpoint is taken.
  const std::vector<std::function<void(nlohmann::json&)>> edits = {
      [](nlohmann::json& j) { j.erase("target_version"); },
      [](nlohmann::json& j) { j["updates"] = 999999; },
      [](nlohmann::json& j) { j["metrics"]["version"] = -77; },
      [](nlohmann::json& j) { j["metrics"]["version"] = "7"; },
  };
  for (size_t e = 0; e < edits.size(); ++e) {
    TempDir dir("bad_record_" + std::to_string(e));
    DqnTrainer t = trained(1);
    t.save_checkpoint(dir.str(), {{"version", 1}});
    t.update(random_batch(tiny_shape(), 8, 9));
    const std::string newest = t.save_checkpoint(dir.str(), {{"version", 2}});
    nlohmann::json j = nlohmann::json::parse(std::ifstream(newest));
    edits[e](j);
    std::ofstream(newest) << j.dump();
    DqnTrainer resumed(tiny_shape(), DqnConfig{}, "cpu", 5);
    nlohmann::json meta;
    ASSERT_TRUE(resumed.load_latest_checkpoint(dir.str(), &meta)) << "edit " << e;
    EXPECT_EQ(resumed.updates(), 1) << "edit " << e << ": the previous checkpoint";
    EXPECT_EQ(meta["metrics"]["version"], 1) << "edit " << e;
    EXPECT_EQ(resumed.online_weights(), trained(1).online_weights()) << "edit " << e << ": nothing of the bad one applied";
  }
}

TEST(CheckpointWeights, anEvaluatorTakesTheNewestOrANamedCheckpointWithoutATrainer) {
  // Generate: checkpoints after 2 and 4 updates
  TempDir dir("weights");
  DqnTrainer t = trained(2);
  const std::vector<uint8_t> at2 = t.online_weights();
  t.save_checkpoint(dir.str(), {{"note", "two"}});
  const Batch batch = random_batch(tiny_shape(), 8, 9);
  for (int i = 0; i < 2; ++i) t.update(batch);
  t.save_checkpoint(dir.str(), {});
  // Check
  std::vector<uint8_t> w;
  nlohmann::json meta;
  ASSERT_TRUE(nets::load_checkpoint_weights(dir.str(), -1, tiny_shape(), &w, &meta));
  EXPECT_EQ(w, t.online_weights());
  EXPECT_EQ(meta["updates"], 4);
  ASSERT_TRUE(nets::load_checkpoint_weights(dir.str(), 2, tiny_shape(), &w, &meta));
  EXPECT_EQ(w, at2);
  EXPECT_EQ(meta["metrics"]["note"], "two");
  EXPECT_FALSE(nets::load_checkpoint_weights(dir.str(), 3, tiny_shape(), &w, nullptr));
  EXPECT_THROW(nets::load_checkpoint_weights(dir.str(), -1, tiny_shape(3), &w, nullptr), nets::CheckpointShapeMismatch);
  // a corrupt newest one: the previous one is taken; named, it is an error (false)
  flip_byte(dir.path() / "vfn-000000000004.ckpt", 200);
  ASSERT_TRUE(nets::load_checkpoint_weights(dir.str(), -1, tiny_shape(), &w, &meta));
  EXPECT_EQ(meta["updates"], 2);
  EXPECT_FALSE(nets::load_checkpoint_weights(dir.str(), 4, tiny_shape(), &w, nullptr));
}

TEST(CheckpointWeights, checkpointsWrittenWithFnv1aChecksumsAreStillRead) {
  // Generate: a checkpoint whose record names the checksum of the older format
  TempDir dir("fnv");
  DqnTrainer t = trained(1);
  t.save_checkpoint(dir.str(), {});
  const auto json_path = dir.path() / "vfn-000000000001.json";
  nlohmann::json meta = nlohmann::json::parse(std::ifstream(json_path));
  std::ifstream data(dir.path() / "vfn-000000000001.ckpt", std::ios::binary);
  const std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(data)), std::istreambuf_iterator<char>());
  meta["checksum_algorithm"] = "fnv1a64";
  meta["checkpoint_checksum"] = nets::hex64(fnv1a64(bytes.data(), bytes.size()));
  std::ofstream(json_path) << meta.dump(2);
  // Check: the trainer resumes from it, the evaluator reads it
  DqnTrainer fresh(tiny_shape(), DqnConfig{}, "cpu", 7);
  ASSERT_TRUE(fresh.load_latest_checkpoint(dir.str(), nullptr));
  EXPECT_EQ(fresh.online_weights(), t.online_weights());
  std::vector<uint8_t> w;
  EXPECT_TRUE(nets::load_checkpoint_weights(dir.str(), -1, tiny_shape(), &w, nullptr));
  // an unknown algorithm is unusable, not silently accepted
  meta["checksum_algorithm"] = "md5";
  std::ofstream(json_path) << meta.dump(2);
  EXPECT_FALSE(nets::load_checkpoint_weights(dir.str(), -1, tiny_shape(), &w, nullptr));
}
