// foresight-monitor: a live view of the fleet from the status topic: per actor env steps/s and
// transitions/s, the learner's updates/s, replay fill, loss, epsilon, policy lag (each actor's
// own: the newest learner version it knew when it sent its last batch minus the newest policy
// that acted in it), recent C (%) and DT. --json prints one JSON object per refresh for scripts;
// --prometheus-port serves the same as Prometheus metrics on GET /metrics (prometheus.hpp),
// --http-port serves the fleet's page (web.hpp, page.html: the processes, charts over the run, one
// AV's view, checkpoints and their evaluations) with the metrics at /metrics on the same port,
// --quiet then prints nothing (a service).
#include "prometheus.hpp"
#include "web.hpp"

#include "foresight/common/cli.hpp"
#include "foresight/transport/dds.hpp"
#include "foresight/common/log.hpp"
#include "foresight/common/printable.hpp"
#include "foresight/common/process.hpp"

#include "foresightPubSubTypes.h"

#include <httplib.h>
#include <nlohmann/json.hpp>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <sstream>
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
  int http_port = 0;  ///< 0: no page
  std::string http_address = "127.0.0.1";
  std::string eval_dir;  ///< foresight-eval --json outputs the page lists by checkpoint
  std::string chart_js = "/usr/share/javascript/chart.js/chart.min.js";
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
      monitor::put_bounded(&rows_, key, s, monotonic_seconds(), kMaxRows);  // forged processes: the oldest row goes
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

/// The newest AvView of each AV (the page's AV view), from the actors' foresight/av_view.
class ViewBoard : public DataReaderListener {
 public:
  void on_data_available(DataReader* reader) override {
    msg::AvView v;
    SampleInfo info;
    while (reader->take_next_sample(&v, &info) == ReturnCode_t::RETCODE_OK) {
      if (info.valid_data) store.add(v, monotonic_seconds());
    }
  }
  monitor::ViewStore store;
};

/// The learner's checkpoint announcements (the page's checkpoints).
class CheckpointListener : public DataReaderListener {
 public:
  explicit CheckpointListener(const std::string& eval_dir) : board(eval_dir) {}
  void on_data_available(DataReader* reader) override {
    msg::CheckpointAnnouncement a;
    SampleInfo info;
    while (reader->take_next_sample(&a, &info) == ReturnCode_t::RETCODE_OK) {
      if (info.valid_data) board.add(a);
    }
  }
  monitor::CheckpointBoard board;
};

/// Asks an actor for one AV's view while a page shows it: a WatchRequest with a 3 s lease, sent
/// again at most once a second per AV, so that the actor stops soon after the page is closed.
class WatchRequester {
 public:
  WatchRequester(net::Participant& p, uint64_t watcher)
      : writer_(p.writer(p.topic(net::kWatchRequestTopic, new msg::WatchRequestPubSubType()), "status_writer")),
        watcher_(watcher) {}
  void watch(uint32_t actor, uint8_t slot) {
    std::lock_guard<std::mutex> lock(mu_);
    const double now = monotonic_seconds();
    double& last = last_[{actor, slot}];
    if (now - last < 1.0) return;
    last = now;
    if (last_.size() > 256) last_.clear();  // bounded (pages asking for many AVs)
    msg::WatchRequest r;
    r.watcher(watcher_);
    r.actor(actor);
    r.slot(slot);
    r.lease_s(3.0f);
    writer_->write(&r);
  }

 private:
  DataWriter* writer_;
  uint64_t watcher_;
  std::mutex mu_;
  std::map<std::pair<uint32_t, uint8_t>, double> last_;
};

/// What the HTTP server serves from.
struct Sources {
  Board* board = nullptr;
  double t0 = 0;
  monitor::FleetHistory* history = nullptr;  ///< nullptr: metrics only (no page)
  ViewBoard* views = nullptr;
  CheckpointListener* checkpoints = nullptr;
  WatchRequester* watcher = nullptr;
  std::string chart_js;  ///< Chart.js's text ("" : not installed)
};

/// An unsigned query parameter of at most `max`, or -1 (missing, not a number, too large).
long query_number(const httplib::Request& req, const char* name, long max) {
  if (!req.has_param(name)) return -1;
  const std::string v = req.get_param_value(name);
  if (v.empty() || v.size() > 10 || v.find_first_not_of("0123456789") != std::string::npos) return -1;
  const long n = std::stol(v);
  return n <= max ? n : -1;
}

/// GET /metrics (and with a page, the page and its API: web.hpp) on address:port in a thread of
/// its own, from bind to destruction.
class WebServer {
 public:
  WebServer(const Sources& src, const std::string& address, int port) : src_(src) {
    // Slow or idle clients are cut after 2 s, requests bounded: a few slow connections cannot
    // blind the endpoint (two did, with 2 threads and httplib's 5 s keep-alive)
    server_.new_task_queue = [] { return new httplib::ThreadPool(4); };
    server_.set_read_timeout(2, 0);
    server_.set_write_timeout(2, 0);
    server_.set_keep_alive_timeout(1);
    server_.set_keep_alive_max_count(20);
    server_.set_payload_max_length(4096);
    server_.Get("/metrics", [this](const httplib::Request&, httplib::Response& res) {
      res.set_content(exporter_.render(src_.board->rows()), "text/plain; version=0.0.4; charset=utf-8");
    });
    if (src_.history != nullptr) {
      serve_page();
    } else {
      server_.Get("/", [](const httplib::Request&, httplib::Response& res) {
        res.set_content("foresight-monitor: the fleet's metrics are at /metrics\n", "text/plain; charset=utf-8");
      });
    }
    server_.set_error_handler([](const httplib::Request& req, httplib::Response& res) {
      if (res.status == 404) res.set_content("foresight-monitor: no such page: " + log::printable(req.path, 200) + "\n", "text/plain; charset=utf-8");
    });
    if (!server_.bind_to_port(address, port))
      throw std::runtime_error("cannot serve on " + address + ":" + std::to_string(port) +
                               " (the port in use, or not an address of this host?)");
    thread_ = std::thread([this] {
      server_.listen_after_bind();
      done_ = true;
    });
  }
  ~WebServer() {
    while (!done_) {  // stop() before the thread listens would be lost: repeat until it has ended
      server_.stop();
      usleep(10000);
    }
    thread_.join();
  }

 private:
  void serve_page() {
    auto json = [](httplib::Response& res, const nlohmann::json& j) {
      res.set_header("Cache-Control", "no-store");
      res.set_content(j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace), "application/json");
    };
    server_.Get("/", [](const httplib::Request&, httplib::Response& res) {
      res.set_content(monitor::page_html(), "text/html; charset=utf-8");
    });
    server_.Get("/chart.js", [this](const httplib::Request&, httplib::Response& res) {
      if (src_.chart_js.empty()) {
        res.status = 404;
        return;
      }
      res.set_header("Cache-Control", "max-age=3600");
      res.set_content(src_.chart_js, "application/javascript");
    });
    server_.Get("/api/fleet", [this, json](const httplib::Request&, httplib::Response& res) {
      json(res, monitor::fleet_json(src_.board->rows(), monotonic_seconds() - src_.t0));
    });
    server_.Get("/api/history", [this, json](const httplib::Request&, httplib::Response& res) {
      json(res, src_.history->to_json());
    });
    server_.Get("/api/watch", [this, json](const httplib::Request&, httplib::Response& res) {
      json(res, src_.views->store.stats_json(monotonic_seconds()));
    });
    server_.Get("/api/checkpoints", [this, json](const httplib::Request&, httplib::Response& res) {
      json(res, src_.checkpoints->board.to_json());
    });
    server_.Get("/api/av", [this, json](const httplib::Request& req, httplib::Response& res) {
      const long actor = query_number(req, "actor", 1L << 31), slot = query_number(req, "slot", 255);
      if (actor < 0 || slot < 0) {
        res.status = 400;
        res.set_content("foresight-monitor: /api/av needs actor=N (an actor id) and slot=K (0-255)\n", "text/plain; charset=utf-8");
        return;
      }
      src_.watcher->watch(static_cast<uint32_t>(actor), static_cast<uint8_t>(slot));
      json(res, src_.views->store.view_json(static_cast<uint32_t>(actor), static_cast<uint32_t>(slot), monotonic_seconds()));
    });
  }

  Sources src_;
  httplib::Server server_;
  monitor::PrometheusExporter exporter_;
  std::atomic<bool> done_{false};
  std::thread thread_;
};

/// Chart.js's text from `path`, or "" with a warning (the page then shows tables only).
std::string read_chart_js(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  if (!in || text.str().empty()) {
    log::warn("foresight-monitor: no Chart.js at ", path, " (Debian package libjs-chart.js): the page shows no charts");
    return "";
  }
  return text.str();
}

void print_table(const std::map<std::string, std::pair<msg::ProcessStatus, double>>& rows, double now, double t0) {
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

int run(const Args& a) {
  const double duration = a.duration_opt->count() ? a.duration : INFINITY;
  install_stop_handlers();
  // (the readers' listeners outlive the participant that calls them)
  Board board;
  ViewBoard views;
  CheckpointListener checkpoints(a.eval_dir);
  monitor::FleetHistory history;
  net::Participant participant("foresight-monitor");
  participant.reader(participant.topic(net::kStatusTopic, new msg::ProcessStatusPubSubType()), "status_reader", &board);
  const double t0 = monotonic_seconds();
  Sources metrics_src;
  metrics_src.board = &board;
  metrics_src.t0 = t0;
  std::unique_ptr<WatchRequester> watcher;
  std::unique_ptr<WebServer> page, metrics;
  if (a.http_port > 0) {
    participant.reader(participant.topic(net::kAvViewTopic, new msg::AvViewPubSubType()), "status_reader", &views);
    participant.reader(participant.topic(net::kCheckpointsTopic, new msg::CheckpointAnnouncementPubSubType()), "latest_reader",
                       &checkpoints);
    watcher = std::make_unique<WatchRequester>(participant, new_process_instance());
    Sources src{&board, t0, &history, &views, &checkpoints, watcher.get(), read_chart_js(a.chart_js)};
    page = std::make_unique<WebServer>(src, a.http_address, a.http_port);
    log::info("foresight-monitor: the fleet's page on http://", a.http_address, ":", a.http_port, "/ (metrics at /metrics)");
  }
  if (a.prometheus_port > 0 && a.prometheus_port != a.http_port) {
    metrics = std::make_unique<WebServer>(metrics_src, a.prometheus_address, a.prometheus_port);
    log::info("foresight-monitor: Prometheus metrics on http://", a.prometheus_address, ":", a.prometheus_port, "/metrics");
  }
  while (!stop_requested() && monotonic_seconds() - t0 < duration) {
    usleep(static_cast<useconds_t>(a.period * 1e6));
    const double now = monotonic_seconds();
    if (page || a.json) {  // one snapshot for the history and the line
      const std::vector<monitor::ProcessRow> rows = board.rows();
      if (page) history.add(now - t0, rows);
      if (!a.quiet && a.json) std::printf("%s\n", monitor::fleet_json(rows, now - t0).dump().c_str());
    }
    if (a.quiet) continue;
    if (!a.json) {
      print_table(board.snapshot(), now, t0);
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
  // a port and the address it binds (only with the port)
  auto listen = [&](const std::string& name, int& port, std::string& address, const std::string& what) {
    CLI::Option* p = cli::add_integer_opt(app, "--" + name + "-port", port, 1, 65535, "serve " + what);
    app.add_option("--" + name + "-address", address,
                   "the address --" + name + "-port binds (default 127.0.0.1: this host only; 0.0.0.0: all)")
        ->type_name("ADDRESS")
        ->needs(p);
    return p;
  };
  listen("prometheus", a.prometheus_port, a.prometheus_address, "Prometheus metrics on GET http://ADDRESS:PORT/metrics");
  CLI::Option* http = listen("http", a.http_port, a.http_address, "the fleet's page on http://ADDRESS:PORT/ (and the metrics at /metrics)");
  app.add_option("--eval-dir", a.eval_dir, "a folder of foresight-eval --json outputs the page lists under their checkpoints")
      ->type_name("DIR")
      ->check(CLI::ExistingDirectory)
      ->needs(http);
  app.add_option("--chart-js", a.chart_js, "Chart.js for the page's charts (default: Debian's libjs-chart.js)")
      ->type_name("FILE")
      ->needs(http);
  app.add_flag("--quiet", a.quiet, "print nothing (with --prometheus-port or --http-port: only serve)")->excludes("--json");
  return cli::run_cli("foresight-monitor", app, argc, argv, [&] {
    if (a.quiet && a.prometheus_port == 0 && a.http_port == 0)
      throw cli::UsageError("--quiet needs --prometheus-port or --http-port (else the monitor shows nothing)");
    if (a.http_port > 0 && a.prometheus_port == a.http_port && a.prometheus_address != a.http_address)
      throw cli::UsageError("--prometheus-port and --http-port are the same port (one server, /metrics on the page's port): "
                            "give it one address, not " + a.prometheus_address + " and " + a.http_address);
    return run(a);
  });
}
