#include "web.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace foresight::monitor {

namespace fs = std::filesystem;
using msg::ProcessStatus;

nlohmann::json process_json(const ProcessRow& row) {
  const ProcessStatus& s = row.status;
  nlohmann::json p{{"role", s.role()}, {"host", s.host()}, {"pid", s.pid()}, {"actor", s.actor()},
                   {"age_s", row.age_s}, {"env_steps_per_s", s.env_steps_per_s()},
                   {"transitions_per_s", s.transitions_per_s()}, {"transitions_total", s.transitions_total()},
                   {"updates_per_s", s.updates_per_s()}, {"replay_size", s.replay_size()},
                   {"replay_capacity", s.replay_capacity()}, {"loss", s.loss()}, {"epsilon", s.epsilon()},
                   {"version", s.version()}, {"rejected", s.rejected()}, {"buffered", s.buffered()},
                   {"dropped", s.dropped()}, {"recent_crash_percent", s.recent_crash_percent()},
                   {"recent_dt", s.recent_dt()}, {"episodes", s.episodes()},
                   {"recent_masked_per_episode", s.recent_masked_per_episode()},
                   {"hpn_version", s.hpn_version()}, {"hpn_updates", s.hpn_updates()},
                   {"hpn_loss", s.hpn_loss()}, {"hpn_validation_loss", s.hpn_validation_loss()},
                   {"rejections", s.rejections()}, {"env_steps", s.env_steps()},
                   {"rate_wait_s", s.rate_wait_s()}, {"samples_per_insert", s.samples_per_insert()},
                   {"gaps", s.gaps()}, {"resent", s.resent()}};
  if (s.role() == "actor" && s.policy_lag() >= 0) p["policy_lag"] = s.policy_lag();  // -1: no learner version known yet
  return p;
}

nlohmann::json fleet_json(const std::vector<ProcessRow>& rows, double time) {
  nlohmann::json out{{"time", time}, {"processes", nlohmann::json::array()}};
  for (const ProcessRow& r : rows) out["processes"].push_back(process_json(r));
  return out;
}

// ---- the run's series

namespace {

/// A JSON number, or null for what JSON cannot hold (NaN, infinities: a loss before any update).
nlohmann::json number(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

}  // namespace

void FleetHistory::add(double time, const std::vector<ProcessRow>& rows) {
  Point p{time, 0, 0, NAN, NAN, NAN, NAN, NAN, NAN};
  bool any_actor = false;
  for (const ProcessRow& r : rows) {
    if (r.age_s > kSilentAfterS) continue;  // a dead actor's last rate does not count
    const ProcessStatus& s = r.status;
    if (s.role() == "actor") {
      p.env_steps_per_s += s.env_steps_per_s();
      any_actor = true;
    } else if (s.role() == "learner") {
      p.updates_per_s = s.updates_per_s();
      p.loss = s.loss();
      p.crash_percent = s.episodes() > 0 || s.recent_dt() > 0 ? s.recent_crash_percent() : NAN;
      p.dt = s.recent_dt() > 0 ? s.recent_dt() : NAN;
      p.hpn_loss = s.hpn_version() >= 0 ? s.hpn_loss() : NAN;
      p.hpn_validation_loss = s.hpn_validation_loss() >= 0 ? s.hpn_validation_loss() : NAN;
      p.replay = static_cast<double>(s.replay_size());
    }
  }
  if (!any_actor) p.env_steps_per_s = NAN;
  std::lock_guard<std::mutex> lock(mu_);
  if (points_.size() >= kMaxPoints) {  // halve the resolution: keep every other point
    size_t j = 0;
    for (size_t i = 0; i < points_.size(); i += 2) points_[j++] = points_[i];
    points_.resize(j);
  }
  points_.push_back(p);
}

size_t FleetHistory::size() const {
  std::lock_guard<std::mutex> lock(mu_);
  return points_.size();
}

nlohmann::json FleetHistory::to_json() const {
  static const std::pair<const char*, double Point::*> kSeries[] = {
      {"time", &Point::t},
      {"env_steps_per_s", &Point::env_steps_per_s},
      {"updates_per_s", &Point::updates_per_s},
      {"loss", &Point::loss},
      {"recent_crash_percent", &Point::crash_percent},
      {"recent_dt", &Point::dt},
      {"hpn_loss", &Point::hpn_loss},
      {"hpn_validation_loss", &Point::hpn_validation_loss},
      {"replay_size", &Point::replay}};
  std::lock_guard<std::mutex> lock(mu_);
  nlohmann::json out = nlohmann::json::object();
  for (const auto& [name, member] : kSeries) {
    nlohmann::json series = nlohmann::json::array();
    for (const Point& p : points_) series.push_back(number(p.*member));
    out[name] = std::move(series);
  }
  return out;
}

// ---- one AV's views

std::string view_problem(const msg::AvView& v) {
  const size_t frame = static_cast<size_t>(v.channels()) * v.height() * v.width();
  if (frame == 0 || frame > ViewStore::kMaxFrameBytes) return "frame of " + std::to_string(frame) + " bytes";
  if (v.frame().size() != frame) return "frame of " + std::to_string(v.frame().size()) + " bytes, not C x H x W";
  if (!(v.frame_value_max() > 0) || !std::isfinite(v.frame_value_max())) return "frame_value_max not positive";
  if (v.k().size() % 5 != 0 || v.k().size() > 5 * 256) return "K not rows x 5";
  const size_t m = v.predicted_frames();
  if (m > 64) return "more than 64 predicted frames";
  if (!v.predicted().empty() && (v.predicted().size() != m * frame || v.arrived().size() != m * frame))
    return "predicted or arrived frames not M x C x H x W";
  if (v.q().size() != 0 && v.q().size() != 5) return "values not 5";
  for (const auto* per_action : {&v.checked(), &v.masked()})
    if (per_action->size() != 5) return "per-action flags not 5";
  if (v.safe_score().size() != 5 || v.min_ttc().size() != 5) return "per-action scores not 5";
  if (v.action() >= 5) return "action out of range";
  return "";
}

bool ViewStore::add(const msg::AvView& v, double now) {
  std::lock_guard<std::mutex> lock(mu_);
  ++received_;
  if (!view_problem(v).empty()) {
    ++rejected_;
    return false;
  }
  put_bounded(&views_, std::make_pair(v.actor(), static_cast<uint32_t>(v.slot())), v, now, kMaxViews);
  return true;
}

nlohmann::json ViewStore::stats_json(double now) const {
  std::lock_guard<std::mutex> lock(mu_);
  nlohmann::json views = nlohmann::json::array();
  for (const auto& [key, v] : views_) views.push_back({{"actor", key.first}, {"slot", key.second}, {"age_s", now - v.second}});
  return {{"views_received", received_}, {"views_rejected", rejected_}, {"views", views}};
}

uint64_t ViewStore::rejected() const {
  std::lock_guard<std::mutex> lock(mu_);
  return rejected_;
}

namespace {

/// Frames as the page draws them: M x C x H x W bytes split into M arrays of C x H x W.
nlohmann::json frames_json(const std::vector<uint8_t>& bytes, size_t frame) {
  nlohmann::json out = nlohmann::json::array();
  for (size_t i = 0; frame > 0 && i + frame <= bytes.size(); i += frame)
    out.push_back(std::vector<uint8_t>(bytes.begin() + static_cast<long>(i), bytes.begin() + static_cast<long>(i + frame)));
  return out;
}

}  // namespace

nlohmann::json ViewStore::view_json(uint32_t actor, uint32_t slot, double now) const {
  std::lock_guard<std::mutex> lock(mu_);
  const auto it = views_.find({actor, slot});
  if (it == views_.end()) return {{"waiting", true}, {"actor", actor}, {"slot", slot}};
  const msg::AvView& v = it->second.first;
  const size_t frame = static_cast<size_t>(v.channels()) * v.height() * v.width();
  static const char* kActions[] = {"LANE_LEFT", "IDLE", "LANE_RIGHT", "FASTER", "SLOWER"};
  nlohmann::json actions = nlohmann::json::array();
  for (int a = 0; a < 5; ++a) {
    nlohmann::json j{{"name", kActions[a]}, {"taken", v.action() == a}, {"checked", v.checked()[a] != 0},
                     {"masked", v.masked()[a] != 0}};
    j["value"] = v.q().empty() ? nlohmann::json(nullptr) : number(v.q()[a]);
    if (v.checked()[a]) {
      j["safe_score_s"] = number(v.safe_score()[a]);
      j["min_ttc_s"] = v.min_ttc()[a] >= 1e9f ? nlohmann::json(nullptr) : number(v.min_ttc()[a]);  // null: nothing closes
    }
    actions.push_back(j);
  }
  std::vector<float> k(v.k().begin(), v.k().end());
  return {{"actor", v.actor()}, {"slot", v.slot()}, {"age_s", now - it->second.second}, {"episode", v.episode()},
          {"t", v.t()}, {"channels", v.channels()}, {"height", v.height()}, {"width", v.width()},
          {"frame_value_max", v.frame_value_max()}, {"frame", std::vector<uint8_t>(v.frame().begin(), v.frame().end())},
          {"k", k}, {"predicted_frames", v.predicted_frames()}, {"predicted_at", v.predicted_at()},
          {"predicted", frames_json(v.predicted(), frame)}, {"arrived", frames_json(v.arrived(), frame)},
          {"hpn_version", v.hpn_version()}, {"values_are_logits", v.values_are_logits()},
          {"prioritized", v.prioritized()}, {"fallback", v.fallback()}, {"actions", actions},
          {"policy_version", v.policy_version()}};
}

// ---- checkpoints and their evaluations

void CheckpointBoard::add(const msg::CheckpointAnnouncement& a) {
  std::lock_guard<std::mutex> lock(mu_);
  announced_[a.version()] = a;
  while (announced_.size() > kMaxCheckpoints) announced_.erase(announced_.begin());  // the oldest versions go
}

namespace {

/// What the page shows of one foresight-eval --json output.
nlohmann::json evaluation_json(const nlohmann::json& j, const std::string& file) {
  nlohmann::json rows = nlohmann::json::array();
  if (j.contains("rows") && j["rows"].is_array()) {
    for (const auto& r : j["rows"]) {
      if (!r.is_object()) continue;
      rows.push_back({{"scenario", r.value("scenario", "")}, {"behaviour", r.value("behaviour", "")},
                      {"episodes", r.value("episodes", 0)}, {"crash_percent", r.value("crash_percent", std::nan(""))},
                      {"dt_mean", r.value("dt_mean", std::nan(""))}, {"safety", r.value("safety", false)}});
    }
  }
  return {{"file", file}, {"policy", j.value("policy", "")}, {"approach", j.value("approach", "")}, {"rows", rows}};
}

}  // namespace

nlohmann::json CheckpointBoard::to_json() const {
  std::map<int64_t, nlohmann::json> evaluations;  // by checkpoint version
  nlohmann::json unmatched = nlohmann::json::array(), errors = nlohmann::json::array();
  if (!eval_dir_.empty()) {
    std::vector<fs::path> files;
    std::error_code ec;
    for (fs::directory_iterator it(eval_dir_, ec), end; !ec && it != end; it.increment(ec)) {
      if (it->path().extension() == ".json" && it->is_regular_file(ec)) files.push_back(it->path());
    }
    if (ec) errors.push_back({{"file", eval_dir_}, {"error", ec.message()}});
    std::sort(files.begin(), files.end());
    if (files.size() > kMaxEvalFiles) {
      errors.push_back({{"file", eval_dir_}, {"error", std::to_string(files.size()) + " files: the first " +
                                                          std::to_string(kMaxEvalFiles) + " are read"}});
      files.resize(kMaxEvalFiles);
    }
    for (const fs::path& f : files) {
      const std::string name = f.filename().string();
      if (fs::file_size(f, ec) > kMaxEvalFileBytes) {
        errors.push_back({{"file", name}, {"error", "larger than 8 MiB"}});
        continue;
      }
      std::ifstream in(f);
      const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
      if (j.is_discarded()) {
        errors.push_back({{"file", name}, {"error", "not JSON"}});
        continue;
      }
      if (!j.is_object() || !j.contains("rows") || !j["rows"].is_array()) continue;  // another record (a run folder's stats)
      const nlohmann::json e = evaluation_json(j, name);
      // the weights version the learner announced is the record's metrics.version (its top-level
      // version counts updates, the checkpoint file's name)
      const nlohmann::json meta = j.contains("checkpoint") && j["checkpoint"].is_object() ? j["checkpoint"] : nlohmann::json::object();
      const nlohmann::json version = meta.contains("metrics") && meta["metrics"].is_object() && meta["metrics"].contains("version")
                                         ? meta["metrics"]["version"]
                                         : meta.value("version", nlohmann::json());
      if (version.is_number_integer()) {
        evaluations[version.get<int64_t>()].push_back(e);
      } else {
        unmatched.push_back(e);
      }
    }
  }
  nlohmann::json list = nlohmann::json::array();
  std::lock_guard<std::mutex> lock(mu_);
  for (auto it = announced_.rbegin(); it != announced_.rend(); ++it) {  // newest first
    const msg::CheckpointAnnouncement& a = it->second;
    list.push_back({{"version", a.version()}, {"updates", a.updates()}, {"crash_percent", number(a.crash_percent())},
                    {"dt", number(a.dt())}, {"size_bytes", a.size_bytes()},
                    {"evaluations", evaluations.count(a.version()) ? evaluations[a.version()] : nlohmann::json::array()}});
    evaluations.erase(a.version());
  }
  for (auto& [version, es] : evaluations)  // evaluated checkpoints that were not announced to this monitor
    for (auto& e : es) {
      e["version"] = version;
      unmatched.push_back(e);
    }
  return {{"eval_dir", eval_dir_}, {"checkpoints", list}, {"evaluations_without_checkpoint", unmatched}, {"eval_errors", errors}};
}

}  // namespace foresight::monitor
