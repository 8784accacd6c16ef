#include "prometheus.hpp"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <sstream>

namespace foresight::monitor {

std::string escape_label_value(const std::string& value) {
  std::string out;
  out.reserve(value.size());
  for (const char c : value) {
    if (c == '\\') {
      out += "\\\\";
    } else if (c == '"') {
      out += "\\\"";
    } else if (c == '\n') {
      out += "\\n";
    } else {
      out += c;
    }
  }
  return out;
}

std::string format_value(double v) {
  if (std::isnan(v)) return "NaN";
  if (std::isinf(v)) return v > 0 ? "+Inf" : "-Inf";
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

std::map<std::string, uint64_t> parse_rejections(const std::string& text) {
  std::map<std::string, uint64_t> out;
  std::istringstream in(text);
  std::string part;
  while (in >> part) {
    const size_t eq = part.rfind('=');
    if (eq == 0 || eq == std::string::npos || eq + 1 == part.size()) continue;
    const std::string digits = part.substr(eq + 1);
    if (!std::all_of(digits.begin(), digits.end(), [](char c) { return c >= '0' && c <= '9'; })) continue;
    char* end = nullptr;
    errno = 0;
    const unsigned long long n = std::strtoull(digits.c_str(), &end, 10);
    if (errno != 0) continue;
    uint64_t& count = out[part.substr(0, eq)];  // a reason twice (not from Rejections::text): the larger
    count = std::max(count, static_cast<uint64_t>(n));
  }
  return out;
}

namespace {

using Status = foresight::msg::ProcessStatus;

enum Roles : unsigned { kActor = 1, kLearner = 2, kOtherRole = 4 };
enum class Type { kGauge, kCounter };

/// A family with one sample per process: its value, and whether the process has it.
struct Family {
  const char* name;
  Type type;
  unsigned roles;
  const char* help;
  double (*value)(const Status&);
  bool (*has)(const Status&);
};

bool always(const Status&) { return true; }

unsigned role_of(const Status& s) {
  if (s.role() == "actor") return kActor;
  if (s.role() == "learner") return kLearner;
  return kOtherRole;
}

const Family kFamilies[] = {
    {"foresight_process_uptime_seconds", Type::kGauge, kActor | kLearner | kOtherRole, "Seconds since the process started.",
     [](const Status& s) { return s.time(); }, always},
    {"foresight_env_steps_per_second", Type::kGauge, kActor, "Policy steps per second over all environments of an actor.",
     [](const Status& s) { return s.env_steps_per_s(); }, always},
    {"foresight_transitions_per_second", Type::kGauge, kActor | kLearner,
     "Transitions (AV steps) per second: made by an actor, received by the learner.",
     [](const Status& s) { return s.transitions_per_s(); }, always},
    {"foresight_transitions_sent_total", Type::kCounter, kActor, "Transitions an actor has sent to the learner.",
     [](const Status& s) { return static_cast<double>(s.transitions_total()); }, always},
    {"foresight_transitions_received_total", Type::kCounter, kLearner, "Transitions the learner has received.",
     [](const Status& s) { return static_cast<double>(s.transitions_total()); }, always},
    {"foresight_updates_per_second", Type::kGauge, kLearner, "Learner updates (minibatch steps) per second.",
     [](const Status& s) { return s.updates_per_s(); }, always},
    {"foresight_replay_size_transitions", Type::kGauge, kLearner,
     "Transitions held in the learner's replay (A2C: n-step samples held).",
     [](const Status& s) { return static_cast<double>(s.replay_size()); }, always},
    {"foresight_replay_capacity_transitions", Type::kGauge, kLearner, "Capacity of the learner's replay.",
     [](const Status& s) { return static_cast<double>(s.replay_capacity()); }, always},
    {"foresight_loss", Type::kGauge, kLearner, "The learner's last training loss.", [](const Status& s) { return s.loss(); },
     always},
    {"foresight_epsilon", Type::kGauge, kActor | kLearner,
     "Exploration epsilon: the schedule's on the learner, the one an actor acts with.",
     [](const Status& s) { return s.epsilon(); }, always},
    {"foresight_weights_version", Type::kGauge, kActor | kLearner,
     "VFN weights version: the newest published by the learner, the one an actor acts with.",
     [](const Status& s) { return static_cast<double>(s.version()); }, [](const Status& s) { return s.version() >= 0; }},
    {"foresight_policy_lag_versions", Type::kGauge, kActor,
     "Learner versions between the newest policy that acted in an actor's last batch and the newest learner version it "
     "knew when it sent it (never negative).",
     [](const Status& s) { return static_cast<double>(s.policy_lag()); }, [](const Status& s) { return s.policy_lag() >= 0; }},
    {"foresight_hpn_version", Type::kGauge, kActor | kLearner,
     "HPN weights version (VFN+P): the learner's, the one an actor predicts with.",
     [](const Status& s) { return static_cast<double>(s.hpn_version()); }, [](const Status& s) { return s.hpn_version() >= 0; }},
    {"foresight_hpn_updates_total", Type::kCounter, kLearner, "HPN updates of the learner (VFN+P).",
     [](const Status& s) { return static_cast<double>(s.hpn_updates()); }, [](const Status& s) { return s.hpn_version() >= 0; }},
    {"foresight_hpn_loss", Type::kGauge, kLearner, "The learner's last HPN training loss (VM + K mean squared error).",
     [](const Status& s) { return s.hpn_loss(); }, [](const Status& s) { return s.hpn_version() >= 0; }},
    {"foresight_hpn_validation_loss", Type::kGauge, kLearner, "The learner's last HPN loss on held-out streams.",
     [](const Status& s) { return s.hpn_validation_loss(); }, [](const Status& s) { return s.hpn_validation_loss() >= 0; }},
    {"foresight_env_steps_total", Type::kCounter, kActor | kLearner,
     "AV steps: sent by an actor, received by the learner (the exploration schedule's clock).",
     [](const Status& s) { return static_cast<double>(s.env_steps()); }, always},
    {"foresight_rate_limiter_wait_seconds_total", Type::kCounter, kActor | kLearner,
     "Seconds waited on the rate limiter: an actor for credit, the learner for data.",
     [](const Status& s) { return s.rate_wait_s(); }, always},
    {"foresight_samples_per_insert", Type::kGauge, kLearner,
     "Transitions drawn for updates per AV step received after the prefill (the rate limiter holds it).",
     [](const Status& s) { return s.samples_per_insert(); }, always},
    {"foresight_episodes_total", Type::kCounter, kActor, "Episodes an actor has finished.",
     [](const Status& s) { return static_cast<double>(s.episodes()); }, always},
    {"foresight_recent_crash_ratio", Type::kGauge, kActor | kLearner,
     "Share of the recent episodes (an actor's own; the learner's: all actors') in which an AV crashed (0 to 1).",
     [](const Status& s) { return s.recent_crash_percent() / 100.0; }, always},
    {"foresight_recent_distance_travelled_meters", Type::kGauge, kActor | kLearner,
     "Mean distance travelled by the AVs in the recent episodes.", [](const Status& s) { return s.recent_dt(); }, always},
    {"foresight_recent_masked_actions_per_episode", Type::kGauge, kActor | kLearner,
     "Actions the safety prioritizer masked per recent episode.",
     [](const Status& s) { return s.recent_masked_per_episode(); }, always},
    {"foresight_buffered_batches", Type::kGauge, kActor, "Transition batches an actor holds while no learner is matched.",
     [](const Status& s) { return static_cast<double>(s.buffered()); }, always},
    {"foresight_dropped_batches_total", Type::kCounter, kActor, "Transition batches an actor dropped from its full buffer.",
     [](const Status& s) { return static_cast<double>(s.dropped()); }, always},
    {"foresight_transition_batches_lost_total", Type::kCounter, kLearner,
     "Transition batches missing from the actors' sequence numbers (lost on the way).",
     [](const Status& s) { return static_cast<double>(s.gaps()); }, always},
    {"foresight_transition_batches_resent_total", Type::kCounter, kActor,
     "Transition batches an actor sent again (after a lost link or a learner's restart).",
     [](const Status& s) { return static_cast<double>(s.resent()); }, always},
    {"foresight_rejected_messages_total", Type::kCounter, kActor | kLearner | kOtherRole,
     "Messages refused at the process's boundary, all reasons (the learner's include malformed steps).",
     [](const Status& s) { return static_cast<double>(s.rejected()); }, always},
};

class Writer {
 public:
  explicit Writer(std::map<std::string, double>* highest) : highest_(highest) {}
  void header(const char* name, Type type, const char* help) {
    out_ << "# HELP " << name << ' ' << help << "\n# TYPE " << name << (type == Type::kCounter ? " counter\n" : " gauge\n");
  }
  void sample(const std::string& name, const std::string& labels, double v, Type type) {
    if (type == Type::kCounter) {  // never backwards within one series
      double& high = (*highest_)[name + labels];
      high = std::max(high, v);
      v = high;
    }
    out_ << name << labels << ' ' << format_value(v) << '\n';
  }
  std::string text() const { return out_.str(); }

 private:
  std::ostringstream out_;
  std::map<std::string, double>* highest_;
};

/// {role="...",host="...",pid="..."[,actor="..."]} and `extra` (name="escaped value", ...).
std::string labels_of(const Status& s, const std::string& extra = "") {
  std::string l = "{role=\"" + escape_label_value(s.role()) + "\",host=\"" + escape_label_value(s.host()) + "\",pid=\"" +
                  std::to_string(s.pid()) + "\"";
  if (s.role() == "actor") l += ",actor=\"" + std::to_string(s.actor()) + "\"";
  if (!extra.empty()) l += "," + extra;
  return l + "}";
}

}  // namespace

std::string PrometheusExporter::render(const std::vector<ProcessRow>& rows) {
  std::lock_guard<std::mutex> lock(mu_);
  Writer w(&highest_);
  w.header("foresight_monitor_processes", Type::kGauge, "Foresight processes the monitor has heard on its DDS domain.");
  w.sample("foresight_monitor_processes", "", static_cast<double>(rows.size()), Type::kGauge);
  w.header("foresight_up", Type::kGauge, "1 while the process's status arrives, 0 once it is silent for more than 5 s.");
  for (const ProcessRow& r : rows) w.sample("foresight_up", labels_of(r.status), r.age_s <= kSilentAfterS ? 1 : 0, Type::kGauge);
  w.header("foresight_status_age_seconds", Type::kGauge, "Seconds since the process's last status.");
  for (const ProcessRow& r : rows) w.sample("foresight_status_age_seconds", labels_of(r.status), r.age_s, Type::kGauge);
  for (const Family& f : kFamilies) {
    w.header(f.name, f.type, f.help);
    for (const ProcessRow& r : rows) {
      const bool silent = r.age_s > kSilentAfterS;
      if (!(f.roles & role_of(r.status)) || !f.has(r.status) || (silent && f.type == Type::kGauge)) continue;
      w.sample(f.name, labels_of(r.status), f.value(r.status), f.type);
    }
  }
  const char* by_reason = "foresight_rejected_messages_by_reason_total";
  w.header(by_reason, Type::kCounter, "Messages refused at the process's boundary, per reason.");
  for (const ProcessRow& r : rows) {
    for (const auto& [reason, n] : parse_rejections(r.status.rejections()))
      w.sample(by_reason, labels_of(r.status, "reason=\"" + escape_label_value(reason) + "\""), static_cast<double>(n), Type::kCounter);
  }
  return w.text();
}

}  // namespace foresight::monitor
