// What foresight-monitor's page reads (web.hpp), without HTTP: the run's history stays bounded
// over a long run, malformed or forged views are refused and bounded, evaluations are matched to
// their checkpoint by the weights version, and --json's lines keep their fields.
#include "web.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

using namespace foresight;

namespace {

monitor::ProcessRow row(const std::string& role, uint32_t pid, double age = 0) {
  monitor::ProcessRow r;
  r.status.role(role);
  r.status.host("h");
  r.status.pid(pid);
  r.status.env_steps_per_s(10);
  r.status.updates_per_s(3);
  r.status.loss(0.5);
  r.status.hpn_version(-1);
  r.status.hpn_validation_loss(-1);
  r.status.recent_dt(200);
  r.status.episodes(4);
  r.age_s = age;
  return r;
}

msg::AvView view(uint32_t actor, uint8_t slot) {
  msg::AvView v;
  v.actor(actor);
  v.slot(slot);
  v.channels(4);
  v.height(8);
  v.width(16);
  v.frame_value_max(1);
  v.frame().assign(4 * 8 * 16, 7);
  v.k().assign(10, 0.5f);
  v.predicted_frames(2);
  v.q().assign(5, 1.0f);
  v.checked().assign(5, 0);
  v.masked().assign(5, 0);
  v.safe_score().assign(5, 0);
  v.min_ttc().assign(5, 0);
  v.action(1);
  return v;
}

}  // namespace

TEST(FleetHistory, sumsTheLiveActorsAndStaysBoundedOverALongRun) {
  monitor::FleetHistory h;
  const std::vector<monitor::ProcessRow> rows{row("actor", 1), row("actor", 2), row("actor", 3, 60), row("learner", 4)};
  h.add(0, rows);
  nlohmann::json j = h.to_json();
  EXPECT_EQ(j["env_steps_per_s"][0], 20.0) << "two live actors; the silent one does not count";
  EXPECT_EQ(j["updates_per_s"][0], 3.0);
  EXPECT_TRUE(j["hpn_loss"][0].is_null()) << "no HPN: null, not a number";
  for (int i = 1; i < 100000; ++i) h.add(i, rows);  // 28 hours at one point a second
  EXPECT_LE(h.size(), monitor::FleetHistory::kMaxPoints);
  j = h.to_json();
  EXPECT_EQ(j["time"].front(), 0.0) << "the whole run, at a coarser resolution";
  EXPECT_GT(j["time"].back().get<double>(), 99000.0);
}

TEST(ViewStore, refusesViewsWhoseSizesDoNotAddUpAndBoundsForgedActors) {
  monitor::ViewStore store;
  EXPECT_TRUE(store.add(view(1, 0), 0));
  msg::AvView bad = view(1, 1);
  bad.frame().resize(10);
  EXPECT_FALSE(store.add(bad, 0));
  bad = view(1, 1);
  bad.predicted().assign(3, 0);  // not M frames
  EXPECT_FALSE(store.add(bad, 0));
  bad = view(1, 1);
  bad.action(9);
  EXPECT_FALSE(store.add(bad, 0));
  bad = view(1, 1);
  bad.channels(60000);
  bad.height(60000);
  EXPECT_FALSE(store.add(bad, 0)) << "a frame of gigabytes announced";
  EXPECT_EQ(store.rejected(), 4u);
  for (uint32_t a = 100; a < 300; ++a) store.add(view(a, 0), 1 + a);
  EXPECT_EQ(store.stats_json(500)["views"].size(), monitor::ViewStore::kMaxViews);
  EXPECT_TRUE(store.view_json(1, 0, 500).contains("waiting")) << "the oldest went";
  const nlohmann::json v = store.view_json(299, 0, 500);
  EXPECT_EQ(v["frame"].size(), 4u * 8 * 16);
  EXPECT_EQ(v["actions"].size(), 5u);
  EXPECT_EQ(v["actions"][1]["taken"], true);
  EXPECT_EQ(v["actions"][1]["value"], 1.0);
}

TEST(CheckpointBoard, listsEvaluationsUnderTheWeightsVersionTheyEvaluatedAndNamesBrokenFiles) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / ("foresight-evals-" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "a.json") << R"({"policy": "checkpoint", "approach": "vfn",
    "checkpoint": {"version": 107, "metrics": {"version": 21}},
    "rows": [{"scenario": "highway", "behaviour": "mixed", "episodes": 3, "crash_percent": 33.3, "dt_mean": 200}]})";
  std::ofstream(dir / "b.json") << "not json";
  std::ofstream(dir / "c.json") << R"({"policy": "idle", "checkpoint": null, "rows": []})";
  std::ofstream(dir / "actor_0.json") << R"({"sent": 5})";  // a run folder's other records: skipped
  monitor::CheckpointBoard board(dir.string());
  for (int64_t version : {20, 21, 22}) {
    msg::CheckpointAnnouncement a;
    a.version(version);
    a.updates(static_cast<uint64_t>(version) * 5);
    board.add(a);
  }
  const nlohmann::json j = board.to_json();
  ASSERT_EQ(j["checkpoints"].size(), 3u);
  EXPECT_EQ(j["checkpoints"][0]["version"], 22) << "newest first";
  EXPECT_EQ(j["checkpoints"][1]["evaluations"].size(), 1u) << "metrics.version 21, not the record's update count";
  EXPECT_EQ(j["checkpoints"][1]["evaluations"][0]["rows"][0]["crash_percent"], 33.3);
  EXPECT_EQ(j["evaluations_without_checkpoint"].size(), 1u) << "the baseline's evaluation";
  ASSERT_EQ(j["eval_errors"].size(), 1u);
  EXPECT_EQ(j["eval_errors"][0]["file"], "b.json");
  for (int64_t version = 100; version < 1000; ++version) {
    msg::CheckpointAnnouncement a;
    a.version(version);
    board.add(a);
  }
  EXPECT_EQ(board.to_json()["checkpoints"].size(), monitor::CheckpointBoard::kMaxCheckpoints);
  std::filesystem::remove_all(dir);
}

TEST(FleetJson, keepsTheFieldsScriptsReadAndAddsGapsAndResent) {
  std::vector<monitor::ProcessRow> rows{row("actor", 5), row("learner", 6)};
  rows[0].status.policy_lag(2);
  rows[1].status.gaps(3);
  const nlohmann::json j = monitor::fleet_json(rows, 1.5);
  EXPECT_EQ(j["time"], 1.5);
  ASSERT_EQ(j["processes"].size(), 2u);
  for (const char* key : {"role", "host", "pid", "actor", "age_s", "env_steps_per_s", "transitions_per_s", "transitions_total",
                          "updates_per_s", "replay_size", "loss", "epsilon", "version", "rejected", "buffered", "dropped",
                          "recent_crash_percent", "recent_dt", "episodes", "hpn_version", "rejections", "env_steps",
                          "rate_wait_s", "samples_per_insert", "gaps", "resent"})
    EXPECT_TRUE(j["processes"][0].contains(key)) << key;
  EXPECT_EQ(j["processes"][0]["policy_lag"], 2);
  EXPECT_FALSE(j["processes"][1].contains("policy_lag")) << "a learner has no lag";
  EXPECT_EQ(j["processes"][1]["gaps"], 3);
}

TEST(Page, isOneSelfContainedDocumentThatLoadsOnlyFromTheMonitor) {
  const std::string page = monitor::page_html();
  EXPECT_NE(page.find("<!DOCTYPE html>"), std::string::npos);
  EXPECT_NE(page.find("src=\"/chart.js\""), std::string::npos);
  EXPECT_EQ(page.find("http://"), std::string::npos);
  EXPECT_EQ(page.find("https://"), std::string::npos);
  EXPECT_EQ(page.find("innerHTML"), std::string::npos) << "wire strings go in with textContent";
}
