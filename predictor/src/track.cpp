#include "foresight/predictor/track.hpp"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iomanip>
#include <sstream>

namespace foresight::predictor {

namespace {

const char* const kColumns[] = {"t", "x", "y", "v", "psi"};
constexpr int kColumnCount = 5;

std::string trim(const std::string& s) {
  const size_t b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return "";
  const size_t e = s.find_last_not_of(" \t\r");
  return s.substr(b, e - b + 1);
}

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> cells;
  std::string cell;
  std::istringstream ss(line);
  while (std::getline(ss, cell, ',')) cells.push_back(trim(cell));
  if (!line.empty() && line.back() == ',') cells.emplace_back();
  return cells;
}

[[noreturn]] void fail(const std::string& name, int line, const std::string& what) {
  throw TrackError(name + ":" + std::to_string(line) + ": " + what);
}

std::string join_columns() {
  std::string s;
  for (int i = 0; i < kColumnCount; ++i) s += (i ? "," : "") + std::string(kColumns[i]);
  return s;
}

}  // namespace

Track parse_track_csv(std::istream& in, const std::string& name) {
  std::string line;
  int line_no = 0;
  bool have_header = false;
  Track track;
  std::vector<int> row_lines;
  while (std::getline(in, line)) {
    ++line_no;
    if (trim(line).empty()) continue;
    const std::vector<std::string> cells = split(line);
    if (!have_header) {
      std::string missing, extra;
      for (const char* k : kColumns) {
        bool found = false;
        for (const auto& c : cells) found |= (c == k);
        if (!found) missing += (missing.empty() ? "" : ", ") + std::string(k);
      }
      for (const auto& c : cells) {
        bool known = false;
        for (const char* k : kColumns) known |= (c == k);
        if (!known) extra += (extra.empty() ? "'" : ", '") + c + "'";
      }
      bool exact = static_cast<int>(cells.size()) == kColumnCount;
      for (int i = 0; exact && i < kColumnCount; ++i) exact = cells[static_cast<size_t>(i)] == kColumns[i];
      if (!exact) {
        std::string what = "header must be '" + join_columns() + "', got '" + trim(line) + "'";
        if (!missing.empty()) what += "; missing column(s) " + missing;
        if (!extra.empty()) what += "; unexpected column(s) " + extra;
        if (missing.empty() && extra.empty()) what += "; columns out of order or repeated";
        fail(name, line_no, what);
      }
      have_header = true;
      continue;
    }
    if (static_cast<int>(cells.size()) != kColumnCount) {
      fail(name, line_no, "expected " + std::to_string(kColumnCount) + " cells (" + join_columns() + "), got " +
                              std::to_string(cells.size()));
    }
    double v[kColumnCount];
    for (int i = 0; i < kColumnCount; ++i) {
      const std::string& c = cells[static_cast<size_t>(i)];
      char* end = nullptr;
      errno = 0;
      v[i] = c.empty() ? 0.0 : std::strtod(c.c_str(), &end);
      if (c.empty() || end != c.c_str() + c.size()) {
        fail(name, line_no, "column " + std::string(kColumns[i]) + ": '" + c + "' is not a number");
      }
      if (!std::isfinite(v[i])) fail(name, line_no, "column " + std::string(kColumns[i]) + ": '" + c + "' is not finite");
    }
    track.push_back({v[0], v[1], v[2], v[3], v[4]});
    row_lines.push_back(line_no);
  }
  if (!have_header) fail(name, line_no == 0 ? 1 : line_no, "empty file: expected the header '" + join_columns() + "'");
  if (static_cast<int>(track.size()) < kMinTrackRows) {
    fail(name, line_no, "needs at least " + std::to_string(kMinTrackRows) + " data rows, got " +
                            std::to_string(track.size()));
  }
  // Every step is compared with the first, so the message points at the first row that deviates.
  const double dt = track[1].t - track[0].t;
  for (size_t i = 1; i < track.size(); ++i) {
    const double step = track[i].t - track[i - 1].t;
    if (!(step > 0.0)) {
      fail(name, row_lines[i], "time " + std::to_string(track[i].t) + " s does not increase (previous row " +
                                   std::to_string(track[i - 1].t) + " s)");
    }
    if (std::abs(step - dt) > kUniformTolerance * dt) {
      std::ostringstream what;
      what << std::setprecision(10) << "non-uniform sampling: step " << step << " s from the previous row, expected "
           << dt << " s as between the first two rows (tolerance " << kUniformTolerance << " relative)";
      fail(name, row_lines[i], what.str());
    }
  }
  return track;
}

Track read_track_csv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw TrackError(path + ": cannot open for reading");
  return parse_track_csv(in, path);
}

void write_track_csv(std::ostream& out, const Track& track) {
  out << join_columns() << '\n';
  char buf[160];
  for (const KinematicState& s : track) {
    std::snprintf(buf, sizeof(buf), "%.15g,%.15g,%.15g,%.15g,%.15g\n", s.t, s.x, s.y, s.v, s.psi);
    out << buf;
  }
}

void write_track_csv(const std::string& path, const Track& track) {
  std::ofstream out(path);
  if (!out) throw TrackError(path + ": cannot open for writing");
  write_track_csv(out, track);
  out.flush();
  if (!out) throw TrackError(path + ": write failed");
}

double sampling_interval(const Track& track) {
  if (track.size() < 2) throw std::invalid_argument("sampling_interval: a track needs at least 2 samples");
  return (track.back().t - track.front().t) / static_cast<double>(track.size() - 1);
}

std::vector<double> horizon_times(const Track& track, double horizon) {
  if (!(horizon > 0.0) || !std::isfinite(horizon)) {
    throw std::invalid_argument("horizon must be a positive number of seconds, got " + std::to_string(horizon));
  }
  const double dt = sampling_interval(track);
  constexpr int kMaxHorizonSteps = 10000000;  // most prediction times given
  // Bounded before the cast: a track sampled every 1e-9 s (or 1e-300 s) made horizon / dt
  // overflow int (undefined behaviour; found by tests/fuzz/fuzz_track_csv under UBSan).
  const double intervals = std::floor(horizon / dt + 1e-9);
  if (!(intervals <= kMaxHorizonSteps)) {
    throw std::invalid_argument("horizon " + std::to_string(horizon) + " s is more than " +
                                std::to_string(kMaxHorizonSteps) + " sampling intervals of " + std::to_string(dt) + " s");
  }
  const int steps = static_cast<int>(intervals);
  if (steps < 1) {
    throw std::invalid_argument("horizon " + std::to_string(horizon) + " s is shorter than the sampling interval " +
                                std::to_string(dt) + " s");
  }
  std::vector<double> times(static_cast<size_t>(steps));
  for (int k = 0; k < steps; ++k) times[static_cast<size_t>(k)] = track.back().t + (k + 1) * dt;
  return times;
}

std::vector<TrackWindow> make_track_windows(const std::vector<Track>& tracks, int history, int future, int stride) {
  if (history < 2 || future < 1 || stride < 1) {
    throw std::invalid_argument("make_track_windows: needs history >= 2, future >= 1, stride >= 1 (got " +
                                std::to_string(history) + ", " + std::to_string(future) + ", " +
                                std::to_string(stride) + ")");
  }
  std::vector<TrackWindow> windows;
  const size_t span = static_cast<size_t>(history + future);
  for (const Track& track : tracks) {
    for (size_t start = 0; start + span <= track.size(); start += static_cast<size_t>(stride)) {
      const auto first = track.begin() + static_cast<std::ptrdiff_t>(start);
      windows.push_back({Track(first, first + history), Track(first + history, first + static_cast<std::ptrdiff_t>(span))});
    }
  }
  return windows;
}

Track integrate_forward_euler(const KinematicState& last, const std::vector<double>& times, const double* v,
                              const double* psi) {
  Track out;
  out.reserve(times.size());
  KinematicState prev = last;
  for (size_t k = 0; k < times.size(); ++k) {
    const double dt = times[k] - prev.t;
    KinematicState s;
    s.t = times[k];
    s.x = prev.x + prev.v * std::cos(prev.psi) * dt;
    s.y = prev.y + prev.v * std::sin(prev.psi) * dt;
    s.v = v[k];
    s.psi = psi[k];
    out.push_back(s);
    prev = s;
  }
  return out;
}

}  // namespace foresight::predictor
