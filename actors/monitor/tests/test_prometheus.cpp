// The monitor's Prometheus exposition (actors/monitor/include/prometheus.hpp) without HTTP: label
// escaping, one HELP and one TYPE line per family, the values of a fleet's statuses, counters that
// never go backwards, the rejections per reason.
#include "prometheus.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

using namespace foresight;

namespace {
msg::ProcessStatus actor_status(uint32_t id) {
  msg::ProcessStatus s;
  s.role("actor");
  s.host("host \"a\"\\b\nc");
  s.pid(1000 + id);
  s.actor(id);
  s.time(12.5);
  s.env_steps_per_s(50.25);
  s.transitions_per_s(150);
  s.transitions_total(1234);
  s.epsilon(0.5);
  s.version(7);
  s.policy_lag(2);
  s.hpn_version(-1);
  s.episodes(9);
  s.recent_crash_percent(25);
  s.recent_dt(410.5);
  s.buffered(1);
  s.dropped(3);
  s.rejected(4);
  s.rejections("second_learner=1 weights_version=3");
  return s;
}
msg::ProcessStatus learner_status() {
  msg::ProcessStatus s;
  s.role("learner");
  s.host("learner-host");
  s.pid(42);
  s.time(30);
  s.updates_per_s(14.5);
  s.transitions_per_s(300);
  s.transitions_total(5000);
  s.replay_size(4000);
  s.replay_capacity(8000);
  s.loss(0.125);
  s.epsilon(0.3);
  s.version(9);
  s.hpn_version(-1);
  s.hpn_validation_loss(-1);
  s.policy_lag(0);  // a learner's lag is no series
  return s;
}

/// The sample lines of `text` as "name{labels}" -> value text.
std::map<std::string, std::string> samples(const std::string& text) {
  std::map<std::string, std::string> out;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    const size_t sp = line.rfind(' ');
    out[line.substr(0, sp)] = line.substr(sp + 1);
  }
  return out;
}

const std::string kActor0 = R"({role="actor",host="host \"a\"\\b\nc",pid="1000",actor="0"})";
const std::string kLearner = R"({role="learner",host="learner-host",pid="42"})";
}  // namespace

TEST(MonitorPrometheus, escapesLabelValuesAndFormatsValues) {
  EXPECT_EQ(monitor::escape_label_value("plain"), "plain");
  EXPECT_EQ(monitor::escape_label_value("a\\b\"c\nd"), "a\\\\b\\\"c\\nd");
  EXPECT_EQ(monitor::format_value(1234), "1234");
  EXPECT_EQ(monitor::format_value(0.1), "0.1");
  EXPECT_EQ(monitor::format_value(-2.5), "-2.5");
  EXPECT_EQ(monitor::format_value(std::numeric_limits<double>::quiet_NaN()), "NaN");
  EXPECT_EQ(monitor::format_value(std::numeric_limits<double>::infinity()), "+Inf");
  EXPECT_EQ(monitor::format_value(-std::numeric_limits<double>::infinity()), "-Inf");
}

TEST(MonitorPrometheus, readsTheRejectionsText) {
  const auto r = monitor::parse_rejections("second_learner=1 weights_version=30");
  ASSERT_EQ(r.size(), 2u);
  EXPECT_EQ(r.at("second_learner"), 1u);
  EXPECT_EQ(r.at("weights_version"), 30u);
  EXPECT_TRUE(monitor::parse_rejections("").empty());
  const auto bad = monitor::parse_rejections("=3 x= y=z a=-1 b=2 b=1");  // only b, the larger count
  ASSERT_EQ(bad.size(), 1u);
  EXPECT_EQ(bad.at("b"), 2u);
}

TEST(MonitorPrometheus, everyFamilyHasOneHelpAndOneTypeLineBeforeItsSamples) {
  monitor::PrometheusExporter ex;
  const std::string text = ex.render({{actor_status(0), 0.5}, {actor_status(1), 0.7}, {learner_status(), 0.2}});
  std::map<std::string, int> help, type;
  std::set<std::string> declared;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream w(line);
    std::string hash, what, name;
    if (line.rfind("# ", 0) == 0) {
      w >> hash >> what >> name;
      if (what == "HELP") ++help[name];
      if (what == "TYPE") {
        ++type[name];
        declared.insert(name);
        std::string t;
        w >> t;
        EXPECT_TRUE(t == "gauge" || t == "counter") << line;
        EXPECT_EQ(t == "counter", name.size() > 6 && name.compare(name.size() - 6, 6, "_total") == 0) << line;
      }
      continue;
    }
    name = line.substr(0, line.find_first_of("{ "));
    EXPECT_EQ(name.rfind("foresight_", 0), 0u) << line;
    EXPECT_TRUE(declared.count(name)) << "a sample before its TYPE line: " << line;
  }
  EXPECT_GE(help.size(), 20u);
  EXPECT_EQ(help.size(), type.size());
  for (const auto& [n, c] : help) {
    EXPECT_EQ(c, 1) << n;
    EXPECT_EQ(type[n], 1) << n;
  }
}

TEST(MonitorPrometheus, aFleetsValuesWithTheirLabels) {
  monitor::PrometheusExporter ex;
  msg::ProcessStatus unknown = actor_status(1);
  unknown.policy_lag(-1);  // no learner version known yet: no lag series
  const auto m = samples(ex.render({{actor_status(0), 0.5}, {unknown, 0.5}, {learner_status(), 0.2}}));
  EXPECT_EQ(m.at("foresight_monitor_processes"), "3");
  EXPECT_EQ(m.at("foresight_up" + kActor0), "1");
  EXPECT_EQ(m.at("foresight_status_age_seconds" + kActor0), "0.5");
  EXPECT_EQ(m.at("foresight_transitions_sent_total" + kActor0), "1234");
  EXPECT_EQ(m.at("foresight_transitions_received_total" + kLearner), "5000");
  EXPECT_EQ(m.count("foresight_transitions_sent_total" + kLearner), 0u);
  EXPECT_EQ(m.at("foresight_env_steps_per_second" + kActor0), "50.25");
  EXPECT_EQ(m.at("foresight_updates_per_second" + kLearner), "14.5");
  EXPECT_EQ(m.at("foresight_replay_size_transitions" + kLearner), "4000");
  EXPECT_EQ(m.at("foresight_replay_capacity_transitions" + kLearner), "8000");
  EXPECT_EQ(m.at("foresight_loss" + kLearner), "0.125");
  EXPECT_EQ(m.at("foresight_weights_version" + kLearner), "9");
  EXPECT_EQ(m.at("foresight_weights_version" + kActor0), "7");
  EXPECT_EQ(m.at("foresight_policy_lag_versions" + kActor0), "2");
  EXPECT_EQ(m.count(R"(foresight_policy_lag_versions{role="actor",host="host \"a\"\\b\nc",pid="1001",actor="1"})"), 0u);
  EXPECT_EQ(m.count("foresight_policy_lag_versions" + kLearner), 0u);
  EXPECT_EQ(m.at("foresight_recent_crash_ratio" + kActor0), "0.25");
  EXPECT_EQ(m.at("foresight_recent_distance_travelled_meters" + kActor0), "410.5");
  EXPECT_EQ(m.at("foresight_episodes_total" + kActor0), "9");
  EXPECT_EQ(m.at("foresight_buffered_batches" + kActor0), "1");
  EXPECT_EQ(m.at("foresight_dropped_batches_total" + kActor0), "3");
  EXPECT_EQ(m.at("foresight_rejected_messages_total" + kActor0), "4");
  const std::string reason = kActor0.substr(0, kActor0.size() - 1) + ",reason=\"weights_version\"}";
  EXPECT_EQ(m.at("foresight_rejected_messages_by_reason_total" + reason), "3");
  EXPECT_EQ(m.count("foresight_hpn_version" + kLearner), 0u) << "no HPN without prediction";
}

TEST(MonitorPrometheus, countersNeverGoBackwardsAndASilentProcessKeepsOnlyItsCounters) {
  monitor::PrometheusExporter ex;
  ex.render({{actor_status(0), 0.5}});
  msg::ProcessStatus older = actor_status(0);  // a status sample that arrived out of order
  older.transitions_total(1000);
  older.dropped(1);
  older.rejections("weights_version=2");
  auto m = samples(ex.render({{older, 0.5}}));
  EXPECT_EQ(m.at("foresight_transitions_sent_total" + kActor0), "1234");
  EXPECT_EQ(m.at("foresight_dropped_batches_total" + kActor0), "3");
  EXPECT_EQ(m.at("foresight_env_steps_per_second" + kActor0), "50.25") << "gauges follow the newest sample";
  m = samples(ex.render({{older, monitor::kSilentAfterS + 1}}));
  EXPECT_EQ(m.at("foresight_up" + kActor0), "0");
  EXPECT_EQ(m.at("foresight_transitions_sent_total" + kActor0), "1234");
  EXPECT_EQ(m.count("foresight_env_steps_per_second" + kActor0), 0u) << "a silent actor's last rate would count in a sum";
  // a restarted actor is another process (another pid): its counters start at its own values
  msg::ProcessStatus restarted = actor_status(0);
  restarted.pid(2000);
  restarted.transitions_total(10);
  m = samples(ex.render({{older, 9}, {restarted, 0.1}}));
  EXPECT_EQ(m.at(R"(foresight_transitions_sent_total{role="actor",host="host \"a\"\\b\nc",pid="2000",actor="0"})"), "10");
}
