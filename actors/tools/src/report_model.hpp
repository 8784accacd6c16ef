// foresight-report's model of an experiment directory (deploy/experiment.sh --out), shared by its
// sections: the cells (one per approach x scenario x behaviour x training seed), their records and
// per-episode results, the seeds of one cell pooled, the references on the cells' evaluation seeds
// and each cell's greedy learning curve. The records are written by deploy/lib/experiment.py; the
// fields read here are checked (a wrong type or range is an error naming the file and the field).
#pragma once

#include "foresight/common/stats.hpp"

#include <nlohmann/json.hpp>

#include <filesystem>
#include <map>
#include <sstream>
#include <string>
#include <vector>

namespace foresight::report {

namespace fs = std::filesystem;
using nlohmann::json;

extern const std::vector<std::string> kSweep;  ///< the merge figure's behaviours

/// One point of a cell's greedy learning curve (deploy/curve.sh's greedy_curve.csv).
struct CurvePoint {
  double env_steps = 0, updates = 0, c = 0, c_lo = 0, c_hi = 0, dt = 0;
  /// standard errors of c (pp) and dt (m) from the point's `episodes` episodes; episodes 0: not
  /// known (a CSV without dt_lo, dt_hi and episodes)
  double c_se = 0, dt_se = 0, episodes = 0;
};

struct Cell {
  std::string id, approach, scenario, behaviour, dir;
  int seed = 0;  ///< the training seed (fleet.seed); a pooled cell: its first
  int seeds = 1;  ///< how many training seeds are in it (pooled: their episodes together)
  json record;
  long n = 0, crashed = 0, av_crash = 0, hv_only = 0;
  std::vector<double> dts;  ///< the episodes' DT
  stats::Interval c_ci;     ///< share, [0, 1]
  stats::MeanSd dt;
  stats::Interval dt_ci;
  std::vector<CurvePoint> curve;  ///< greedy learning curve, oldest first (empty: none recorded)
  /// The prioritizer's look-ahead the evaluation ran with ("off": none; "?": not recorded), from its
  /// eval.json or, for one merged before eval.json named it, the first worker's file
  std::string look_ahead = "?";
  double c() const { return n ? 100.0 * crashed / n : 0.0; }
};

struct Experiment {
  std::string dir;
  json plan;
  std::vector<Cell> cells;           ///< every recorded cell, each training seed on its own
  std::vector<Cell> pooled;          ///< one per approach x scenario x behaviour: its seeds' episodes together
  std::vector<std::string> missing;  ///< planned cells without a record
  std::vector<Cell> baselines;       ///< always-IDLE without a prioritizer per scenario and behaviour ("idle")
  /// "S__B/idle_LOOKAHEAD", "S__B/untrained_APPROACH": the references on the cells' evaluation seeds
  std::map<std::string, Cell> references;
  /// "APPROACH/S__B": always-IDLE under each seed's own trained prioritizer (its HPN: the
  /// references idle_own_CELL that experiment.sh adds for hpn-gp cells), the seeds pooled; only
  /// where every seed has one
  std::map<std::string, Cell> own_prioritizer;
  /// The pooled cell (every seed) of approach a on s under b; "idle": the baseline; or nullptr.
  const Cell* find(const std::string& a, const std::string& s, const std::string& b) const;
  /// Each seed's cell of approach a on s under b, in seed order.
  std::vector<const Cell*> seeds_of(const std::string& a, const std::string& s, const std::string& b) const;
  const Cell* reference(const std::string& s, const std::string& b, const std::string& name) const;
};

struct Report {
  const Experiment& x;
  json paper;
  std::string img_dir, img_rel, predict_dir;
  std::ostringstream md;
  std::vector<std::string> approaches, scenarios;  ///< present in the experiment, in the paper's order
  std::string command;  ///< this report's command line
  int order_same = 0, order_total = 0;  ///< cells ranked as the paper ranks them (order())
};

std::string name_of(const std::string& approach);
std::string fmt(const char* f, double a);
std::string fmt(const char* f, double a, double b2);
std::string read_text(const std::string& path);
Experiment read_experiment(const std::string& dir);
std::string c_cell(const Cell* c);
std::string dt_cell(const Cell* c);
double paper_c(const Report& r, const std::string& a, const std::string& s);
/// The scenario x behaviour blocks present, in the report's order: mixed per scenario, then the sweep.
std::vector<std::pair<std::string, std::string>> blocks(const Report& r);

// report_verdicts.cpp: the comparison at equal AV steps with the references, the greedy curves,
// and every verdict computed from the records
void comparison(Report& r);
void greedy_curves(Report& r);
void verdicts(Report& r);

}  // namespace foresight::report
