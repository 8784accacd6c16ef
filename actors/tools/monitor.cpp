// foresight-monitor: a live view of the fleet from the status topic: per actor env steps/s and
// transitions/s, the learner's updates/s, replay fill, loss, epsilon, policy lag (each actor's
// own: the newest learner version it knew when it sent its last batch minus the newest policy
// that acted in it), recent C (%) and DT. --json prints one JSON object per refresh for scripts;
// --prometheus-port serves the same as Prometheus metrics on GET /metrics (prometheus.hpp),
// --quiet then prints nothing (a service).
#include "prometheus.hpp"

#include "foresight/common/cli.hpp"
#include "foresight/common/dds.hpp"
#include "foresight/common/log.hpp"
#include "foresight/common/printable.hpp"
#include "foresight/common/process.hpp"

#include "foresightPubSubTypes.h"

#include <httplib.h>
#include <nlohmann/json.hpp>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <thread>

using namespace foresight;
using namespace eprosima::fastdds::dds;
namespace msg = foresight::msg;

namespace {

struct Args {
  bool json = false;
  double period = 1.0;
  double duration = 0;  ///< [s]; without --duration, until SIGINT/SIGTERM
  CLI::Option* duration_opt = nullptr;
  int prometheus_port = 0;  ///< 0: no metrics endpoint
  std::string prometheus_address = "127.0.0.1";
  bool quiet = false;
};

class Board : public DataReaderListener {
 public:
  void on_data_available(DataReader* reader) override {
    msg::ProcessStatus s;
    SampleInfo info;
    while (reader->take_next_sample(&s, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      // strings from the wire: escaped (a host that is not UTF-8 made --json exit) and bounded
      s.role(log::printable(s.role(), 16));
      s.host(log::printable(s.host(), 64));
      s.rejections(log::printable(s.rejections(), 512));
      std::lock_guard<std::mutex> lock(mu_);
      const std::string key = s.role() + "/" + s.host() + "/" + std::to_string(s.pid());
      if (rows_.size() >= kMaxRows && rows_.find(key) == rows_.end()) {  // forged processes: the oldest row goes
        auto oldest = rows_.begin();
        for (auto it = rows_.begin(); it != rows_.end(); ++it)
          if (it->second.second < oldest->second.second) oldest = it;
        rows_.erase(oldest);
      }
      rows_[key] = {s, monotonic_seconds()};
    }
  }
  std::map<std::string, std::pair<msg::ProcessStatus, double>> snapshot() {
    std::lock_guard<std::mutex> lock(mu_);
    return rows_;
  }
  /// Every process with the seconds since its last status.
  std::vector<monitor::ProcessRow> rows() {
    const double now = monotonic_seconds();
    std::vector<monitor::ProcessRow> out;
    for (const auto& [k, r] : snapshot()) out.push_back({r.first, now - r.second});
    return out;
  }

 private:
  static constexpr size_t kMaxRows = 1024;
  std::mutex mu_;
  std::map<std::string, std::pair<msg::ProcessStatus, double>> rows_;
};

/// GET /metrics on address:port in a thread of its own, from bind to destruction.
class MetricsServer {
 public:
  MetricsServer(Board& board, const std::string& address, int port) {
    // Slow or idle clients are cut after 2 s, requests bounded: a few slow connections cannot
    // blind the endpoint (two did, with 2 threads and httplib's 5 s keep-alive)
    server_.new_task_queue = [] { return new httplib::ThreadPool(4); };
    server_.set_read_timeout(2, 0);
    server_.set_write_timeout(2, 0);
    server_.set_keep_alive_timeout(1);
    server_.set_keep_alive_max_count(20);
    server_.set_payload_max_length(4096);
    server_.Get("/metrics", [this, &board](const httplib::Request&, httplib::Response& res) {
      res.set_content(exporter_.render(board.rows()), "text/plain; version=0.0.4; charset=utf-8");
    });
    server_.Get("/", [](const httplib::Request&, httplib::Response& res) {
      res.set_content("foresight-monitor: the fleet's metrics are at /metrics\n", "text/plain; charset=utf-8");
    });
    if (!server_.bind_to_port(address, port))
      throw std::runtime_error("cannot serve metrics on " + address + ":" + std::to_string(port) +
                               " (the port in use, or not an address of this host?)");
    thread_ = std::thread([this] {
      server_.listen_after_bind();
      done_ = true;
    });
    log::info("foresight-monitor: Prometheus metrics on http://", address, ":", port, "/metrics");
  }
  ~MetricsServer() {
    while (!done_) {  // stop() before the thread listens would be lost: repeat until it has ended
      server_.stop();
      usleep(10000);
    }
    thread_.join();
  }

 private:
  httplib::Server server_;
  monitor::PrometheusExporter exporter_;
  std::atomic<bool> done_{false};
  std::thread thread_;
};

int run(const Args& a) {
  const bool json = a.json;
  const double period = a.period;
  const double duration = a.duration_opt->count() ? a.duration : INFINITY;
  install_stop_handlers();
  Board board;  // a reader's listener outlives the participant that calls it
  net::Participant participant("foresight-monitor");
  participant.reader(participant.topic(net::kStatusTopic, new msg::ProcessStatusPubSubType()), "status_reader", &board);
  std::unique_ptr<MetricsServer> metrics;
  if (a.prometheus_port > 0) metrics = std::make_unique<MetricsServer>(board, a.prometheus_address, a.prometheus_port);
  const double t0 = monotonic_seconds();
  while (!stop_requested() && monotonic_seconds() - t0 < duration) {
    usleep(static_cast<useconds_t>(period * 1e6));
    if (a.quiet) continue;
    const auto rows = board.snapshot();
    const double now = monotonic_seconds();
    if (json) {
      nlohmann::json out{{"time", now - t0}, {"processes", nlohmann::json::array()}};
      for (const auto& [k, r] : rows) {
        const auto& s = r.first;
        nlohmann::json p{{"role", s.role()}, {"host", s.host()}, {"pid", s.pid()}, {"actor", s.actor()},
                         {"age_s", now - r.second}, {"env_steps_per_s", s.env_steps_per_s()},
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
                         {"rate_wait_s", s.rate_wait_s()}, {"samples_per_insert", s.samples_per_insert()}};
        if (s.role() == "actor" && s.policy_lag() >= 0) p["policy_lag"] = s.policy_lag();  // -1: no learner version known yet
        out["processes"].push_back(p);
      }
      std::printf("%s\n", out.dump().c_str());
    } else {
      std::printf("\033[2J\033[H");
      std::printf("Foresight fleet (domain %d)   t=%.0fs\n\n", net::domain_id(), now - t0);
      std::printf("%-8s %-6s %7s %9s %9s %8s %12s %9s %7s %8s %5s %8s %7s %9s %7s %9s %5s\n", "role", "id", "pid", "env st/s",
                  "trans/s", "upd/s", "replay", "loss", "eps", "version", "lag", "C(%)", "DT(m)", "masked/ep", "hpn v",
                  "hpn val", "age");
      for (const auto& [k, r] : rows) {
        const auto& s = r.first;
        char replay[48] = "-", lag[24] = "-";
        if (s.role() == "learner") std::snprintf(replay, sizeof replay, "%lu/%lu", (unsigned long)s.replay_size(), (unsigned long)s.replay_capacity());
        if (s.role() == "actor" && s.policy_lag() >= 0) std::snprintf(lag, sizeof lag, "%ld", (long)s.policy_lag());
        char hpn_v[24] = "-", hpn_val[24] = "-";
        if (s.hpn_version() >= 0) std::snprintf(hpn_v, sizeof hpn_v, "%ld", (long)s.hpn_version());
        if (s.role() == "learner" && s.hpn_validation_loss() >= 0) std::snprintf(hpn_val, sizeof hpn_val, "%.5f", s.hpn_validation_loss());
        std::printf("%-8s %-6u %7u %9.1f %9.1f %8.1f %12s %9.4f %7.3f %8ld %5s %8.1f %7.1f %9.2f %7s %9s %4.0fs%s\n", s.role().c_str(),
                    s.actor(), s.pid(), s.env_steps_per_s(), s.transitions_per_s(), s.updates_per_s(), replay, s.loss(),
                    s.epsilon(), (long)s.version(), lag, s.recent_crash_percent(), s.recent_dt(), s.recent_masked_per_episode(),
                    hpn_v, hpn_val, now - r.second,
                    now - r.second > monitor::kSilentAfterS ? "  (silent)" : "");
        if (s.rejected()) {
          std::printf("         refused messages: %lu%s%s%s\n", (unsigned long)s.rejected(), s.rejections().empty() ? "" : " (",
                      s.rejections().c_str(), s.rejections().empty() ? "" : ")");
        }
        if (s.env_steps() > 0 || s.rate_wait_s() > 0) {
          std::printf("         %lu AV steps %s, %.1f s waited on the rate limiter%s\n", (unsigned long)s.env_steps(),
                      s.role() == "learner" ? "received" : "sent", s.rate_wait_s(),
                      s.role() == "learner" ? (" (for data), " + std::to_string(s.samples_per_insert()).substr(0, 5) +
                                               " samples per AV step").c_str()
                                            : " (for credit)");
        }
        if (s.role() == "actor" && (s.buffered() || s.dropped())) {
          std::printf("         holding %lu batch(es) for the learner, dropped %lu\n", (unsigned long)s.buffered(), (unsigned long)s.dropped());
        }
      }
      if (rows.empty()) std::printf("(no process seen yet)\n");
    }
    std::fflush(stdout);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Shows every Foresight process on DDS domain $FORESIGHT_DOMAIN, refreshed every --period seconds.",
               "foresight-monitor"};
  Args a;
  app.add_flag("--json", a.json, "print one JSON object per refresh instead of the table");
  cli::add_number(app, "--period", a.period, 0.05, 3600, "refresh period [s]");
  a.duration_opt = cli::add_number_opt(app, "--duration", a.duration, 0, 1000000, "stop after this long [s], default: on SIGINT/SIGTERM");
  CLI::Option* port = cli::add_integer_opt(app, "--prometheus-port", a.prometheus_port, 1, 65535,
                                           "serve Prometheus metrics on GET http://ADDRESS:PORT/metrics");
  app.add_option("--prometheus-address", a.prometheus_address,
                 "the address the metrics endpoint binds (default 127.0.0.1: this host only; 0.0.0.0: all)")
      ->type_name("ADDRESS")
      ->needs(port);
  app.add_flag("--quiet", a.quiet, "print nothing (with --prometheus-port: only serve the metrics)")->needs(port)->excludes("--json");
  return cli::run_cli("foresight-monitor", app, argc, argv, [&] { return run(a); });
}
