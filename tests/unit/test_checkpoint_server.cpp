// The checkpoint server's lookup (newest, by weights version, an unknown version, a corrupt one)
// and the files a pull writes, without DDS (learner/app/include/checkpoint_server.hpp, nets/checkpoint.hpp).
#include "checkpoint_server.hpp"

#include "foresight/common/atomic_file.hpp"
#include "foresight/common/checksum.hpp"
#include "foresight/nets/checkpoint.hpp"
#include "foresight/nets/weights.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

using namespace foresight;
namespace fs = std::filesystem;

namespace {

const nets::NetworkShape kShape{1, 3, 8, 8, 5};

/// A scratch directory removed at the end of the test.
struct ScratchDir {
  std::string path;
  explicit ScratchDir(const std::string& name)
      : path((fs::temp_directory_path() / (name + "-" + std::to_string(getpid()))).string()) {
    fs::remove_all(path);
  }
  ~ScratchDir() { fs::remove_all(path); }
};

/// A checkpoint after `updates` updates holding weights version `version`; returns its .json path.
std::string write_one(const std::string& dir, int64_t updates, int64_t version) {
  nets::CheckpointContents c;
  c.online.assign(static_cast<size_t>(100 + updates), static_cast<uint8_t>(updates));
  c.target = c.online;
  c.optimizer = "adam " + std::to_string(updates);
  const nlohmann::json meta{{"format", nets::kCheckpointFormat}, {"shape", nets::shape_json(kShape)},
                            {"version", updates},
                            {"updates", updates},
                            {"target_version", updates},
                            {"metrics", {{"version", version}, {"phase", 0}, {"transitions", 10 * updates}}}};
  return nets::write_checkpoint(dir, updates, c, meta);
}

std::string text_of(const std::string& path) {
  const std::vector<uint8_t> b = read_file(path);
  return std::string(b.begin(), b.end());
}

}  // namespace

TEST(CheckpointServer, servesTheNewestOrTheOneOfAVersionAndNamesAnUnknownVersion) {
  ScratchDir d("ckpt-server");
  write_one(d.path, 10, 1);
  const std::string v2 = write_one(d.path, 20, 2);
  const std::string v3 = write_one(d.path, 30, 3);
  nets::CheckpointFiles f;
  std::string error;
  ASSERT_TRUE(learner_app::find_served_checkpoint(d.path, -1, &f, &error)) << error;
  EXPECT_EQ(f.updates, 30);
  EXPECT_EQ(f.version, 3);
  EXPECT_EQ(f.record, text_of(v3));  // the record as on disk, byte for byte
  EXPECT_EQ(f.data, read_file(d.path + "/vfn-000000000030.ckpt"));

  ASSERT_TRUE(learner_app::find_served_checkpoint(d.path, 2, &f, &error)) << error;
  EXPECT_EQ(f.updates, 20);
  EXPECT_EQ(f.record, text_of(v2));

  EXPECT_FALSE(learner_app::find_served_checkpoint(d.path, 9, &f, &error));
  EXPECT_EQ(error, "no checkpoint of version 9 in this learner; newest is 3");
}

TEST(CheckpointServer, skipsACorruptCheckpointAndSaysWhyTheOneAskedForIsUnusable) {
  ScratchDir d("ckpt-server-corrupt");
  write_one(d.path, 10, 1);
  write_one(d.path, 20, 2);
  {  // one byte of the newest data file flipped
    std::fstream io(d.path + "/vfn-000000000020.ckpt", std::ios::in | std::ios::out | std::ios::binary);
    io.seekp(20);
    io.put('\x55');
  }
  nets::CheckpointFiles f;
  std::string error;
  ASSERT_TRUE(learner_app::find_served_checkpoint(d.path, -1, &f, &error)) << error;
  EXPECT_EQ(f.updates, 10);  // the newest valid one
  EXPECT_FALSE(learner_app::find_served_checkpoint(d.path, 2, &f, &error));
  EXPECT_NE(error.find("the checkpoint of version 2 in this learner is unusable: checksum mismatch"), std::string::npos) << error;
}

TEST(CheckpointServer, anEmptyDirectoryHasNothingToServe) {
  ScratchDir d("ckpt-server-empty");
  nets::CheckpointFiles f;
  std::string error;
  EXPECT_FALSE(learner_app::find_served_checkpoint(d.path, -1, &f, &error));
  EXPECT_EQ(error, "this learner has no valid checkpoint yet");
  EXPECT_FALSE(learner_app::find_served_checkpoint(d.path, 4, &f, &error));
  EXPECT_EQ(error, "no checkpoint of version 4 in this learner; it has no valid checkpoint yet");
}

TEST(CheckpointServer, aPulledCheckpointIsWrittenByteForByteAndOnlyWhenItFitsItsRecord) {
  ScratchDir from("ckpt-pull-from"), to("ckpt-pull-to");
  const std::string json = write_one(from.path, 40, 4);
  const std::string record = text_of(json);
  std::vector<uint8_t> data = read_file(from.path + "/vfn-000000000040.ckpt");

  std::vector<uint8_t> flipped = data;
  flipped[5] ^= 1;
  EXPECT_THROW(nets::check_checkpoint_files(record, flipped), std::runtime_error);
  EXPECT_THROW(nets::check_checkpoint_files(record, std::vector<uint8_t>(data.begin(), data.end() - 1)), std::runtime_error);
  nlohmann::json elsewhere = nlohmann::json::parse(record);
  elsewhere["checkpoint_file"] = "../../escape.ckpt";
  EXPECT_THROW(nets::check_checkpoint_files(elsewhere.dump(), data), std::runtime_error);
  EXPECT_FALSE(fs::exists(to.path));  // nothing written for any of them

  const nets::CheckpointFiles f = nets::check_checkpoint_files(record, std::move(data));
  EXPECT_EQ(f.version, 4);
  const std::string written = nets::write_checkpoint_files(to.path, f);
  EXPECT_EQ(written, to.path + "/vfn-000000000040.json");
  EXPECT_EQ(text_of(written), record);
  EXPECT_EQ(read_file(to.path + "/vfn-000000000040.ckpt"), read_file(from.path + "/vfn-000000000040.ckpt"));
  // and it reads back as a checkpoint of that network
  EXPECT_NO_THROW(nets::read_checkpoint(written, kShape));
  size_t files = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(to.path)) ++files;
  EXPECT_EQ(files, 2u);  // no temporary left beside them
}

TEST(CheckpointRequests, aNewerRequestOfTheSameRequesterReplacesItsOlderOnes) {
  learner_app::CheckpointRequests q;
  msg::CheckpointRequest a, b, c;
  a.requester(1);
  a.request(1);
  b.requester(2);
  b.request(1);
  c.requester(1);
  c.request(2);
  q.add(a);
  q.add(b);
  EXPECT_FALSE(q.superseded(a));
  q.add(c);
  EXPECT_EQ(q.queued(), 2u);
  EXPECT_TRUE(q.superseded(a));
  msg::CheckpointRequest r;
  ASSERT_TRUE(q.next(&r, 0));
  EXPECT_EQ(r.requester(), 2u);
  ASSERT_TRUE(q.next(&r, 0));
  EXPECT_EQ(r.requester(), 1u);
  EXPECT_EQ(r.request(), 2u);
  EXPECT_FALSE(q.next(&r, 0.01));
}

// issue 23, item 11: 3,000 requests in 0.2 s made the learner serve 203 MB
TEST(CheckpointRequests, aBurstOfRequestsIsBoundedByTheRateLimit) {
  learner_app::CheckpointRequests q;
  msg::CheckpointRequest r;
  for (uint32_t i = 0; i < 3000; ++i) {
    r.requester(1000 + i);
    r.request(1);
    q.add(r, 10.0 + i * 0.2 / 3000);
  }
  EXPECT_EQ(q.queued(), 8u) << "the burst, no more";
  EXPECT_EQ(q.rate_refused(), 2992u);
  r.requester(7);
  q.add(r, 10.2 + 3.0);  // a minute's rate: one more token after 3 s
  EXPECT_EQ(q.queued(), 9u);
}


// issue 23, item 11: a pulled file was checked against its record only, then renamed over a good
// one of that name; verify_checkpoint_files decodes it for the network that will load it first
TEST(CheckpointServer, aPulledCheckpointIsDecodedForItsNetworkBeforeItIsWritten) {
  ScratchDir from("ckpt-verify-from");
  nets::CheckpointContents c;
  const std::vector<float> w(12, 0.5f);
  nets::WeightsWriter writer(4, 1);
  writer.add("fc.weight", {3, 4}, w.data());
  c.online = writer.finish();
  c.target = c.online;
  c.optimizer = "adam";
  const nlohmann::json meta{{"format", nets::kCheckpointFormat}, {"shape", nets::shape_json(kShape)}, {"version", 40},
                            {"updates", 40}, {"target_version", 40}, {"metrics", {{"version", 4}, {"phase", 0}, {"transitions", 400}}}};
  const std::string json = nets::write_checkpoint(from.path, 40, c, meta);
  const std::string record = text_of(json);
  const std::vector<uint8_t> data = read_file(from.path + "/vfn-000000000040.ckpt");
  EXPECT_NO_THROW(nets::verify_checkpoint_files(nets::check_checkpoint_files(record, data), kShape, false));
  EXPECT_THROW(nets::verify_checkpoint_files(nets::check_checkpoint_files(record, data), kShape, true), std::runtime_error)
      << "VFN+P needs the HPN";
  EXPECT_THROW(nets::verify_checkpoint_files(nets::check_checkpoint_files(record, data), nets::NetworkShape{1, 4, 8, 8, 5}, false),
               nets::CheckpointShapeMismatch);
  // a byte of the weights flipped under a record whose checksum was made to fit: passes the
  // record's checks, refused by the decoding
  std::vector<uint8_t> forged = data;
  forged[30] ^= 0x5a;
  nlohmann::json forged_record = nlohmann::json::parse(record);
  forged_record["checkpoint_checksum"] = nets::hex64(xxh3_64(forged.data(), forged.size()));
  const nets::CheckpointFiles f = nets::check_checkpoint_files(forged_record.dump(2) + "\n", forged);
  EXPECT_THROW(nets::verify_checkpoint_files(f, kShape, false), std::runtime_error);
}
