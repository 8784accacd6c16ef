#include "episode_log.hpp"

#include "foresight/common/log.hpp"

#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <stdexcept>

namespace foresight::learner_app {

EpisodeLog::EpisodeLog(const std::string& csv_path, size_t window) : path_(csv_path), recent_(window) {
  if (csv_path.empty()) return;
  const bool fresh = !std::ifstream(csv_path).good();
  file_ = std::fopen(csv_path.c_str(), "a");
  if (!file_) throw std::runtime_error("cannot open '" + csv_path + "' for appending: " + std::strerror(errno));
  if (fresh && (std::fprintf(file_, "time_s,version,updates,actor,episode,crashed,dt_av,mean_return,length,masked,fallbacks,"
                                     "av_crash,hv_only_crash,dt_all\n") < 0 || std::fflush(file_) != 0))
    fail("its header");
}

void EpisodeLog::fail(const char* what) {
  failure_ = "cannot write " + std::string(what) + " to the episode log '" + path_ + "': " + std::strerror(errno) +
             " (the log is incomplete from here on)";
  log::error("learner: ", failure_);
  std::fclose(file_);
  file_ = nullptr;
}

EpisodeLog::~EpisodeLog() {
  if (file_) std::fclose(file_);
}

void EpisodeLog::add(const msg::EpisodeSummary& e, double time_s, int64_t version, int64_t updates) {
  // a summary with a non-finite figure would blank the learning curve (issue 12, item 11)
  if (!std::isfinite(e.dt_av()) || !std::isfinite(e.mean_return()) || !std::isfinite(e.dt_all())) {
    if (non_finite_++ == 0) log::warn("learner: ignored an episode summary of actor ", e.actor(), " with a non-finite DT or return");
    return;
  }
  recent_.add(e.crashed(), e.dt_av(), e.masked());
  if (!file_) return;
  const int n = std::fprintf(file_, "%.3f,%lld,%lld,%u,%llu,%d,%.2f,%.4f,%u,%u,%u,%d,%d,%.2f\n", time_s, static_cast<long long>(version),
                             static_cast<long long>(updates), e.actor(), static_cast<unsigned long long>(e.episode()),
                             e.crashed() ? 1 : 0, e.dt_av(), e.mean_return(), e.length(), e.masked(), e.fallbacks(),
                             e.av_crash() ? 1 : 0, e.hv_only_crash() ? 1 : 0, e.dt_all());
  if (n < 0 || std::fflush(file_) != 0) fail("an episode");
}

}  // namespace foresight::learner_app
