// foresight-report: the experiment's report (docs/results.md) from the cell records that
// deploy/experiment.sh wrote: Table III (C % per approach and scenario, mixed drivers) beside the
// paper's, DT, 95 % confidence intervals computed from each cell's per-episode results, the
// approaches' order against the paper's cell by cell, the merge behaviour sweep and the learning
// curves as PNG (foresight/common/plot.hpp), H1 from deploy/predict-eval.sh's output, H2 from the
// VFN+P / VFN cells, and a discussion of the differences from the measured figures. Every number
// in it comes from a file under the experiment directory or the predictor's evaluation.
#include "report_model.hpp"

#include "foresight/common/atomic_file.hpp"
#include "foresight/common/cli.hpp"
#include "foresight/common/config.hpp"
#include "foresight/common/plot.hpp"
#include "foresight/common/stats.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <tuple>
#include <vector>

namespace foresight::report {

// The approaches' names: the experiment's approach table (foresight-learner --list-approaches,
// kept in its plan); "idle" is the reference.
std::map<std::string, std::string> g_names{{"idle", "always-IDLE (reference)"}};
const std::vector<std::string> kSweep{"conservative", "aggressive", "mixed"};

std::string name_of(const std::string& approach) {
  const auto it = g_names.find(approach);
  return it == g_names.end() ? approach : it->second;
}

std::string fmt(const char* f, double a) {
  char b[64];
  std::snprintf(b, sizeof b, f, a);
  return b;
}
std::string fmt(const char* f, double a, double b2) {
  char b[96];
  std::snprintf(b, sizeof b, f, a, b2);
  return b;
}

std::string read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read " + path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

json read_json(const std::string& path) { return parse_json_bounded(read_text(path), path); }

void read_episodes(Cell* c, const std::string& epath, long expected);
std::vector<std::vector<std::string>> read_csv(const std::string& path);

/// A cell's greedy learning curve: deploy/curve.sh's CSV (env_steps, updates, crash_percent,
/// crash_lo, crash_hi, dt_mean[, dt_lo, dt_hi, episodes, ...]), sorted by AV steps then updates.
/// With dt_lo, dt_hi and episodes, a point also carries its standard errors (binomial for C, the
/// 95 % interval's half width / 1.96 for DT).
void read_curve(Cell* c, const std::string& path) {
  const auto rows = read_csv(path);
  if (rows.empty() || rows[0].size() < 6 || rows[0][0] != "env_steps" || rows[0][2] != "crash_percent" || rows[0][5] != "dt_mean")
    throw std::runtime_error(path + ": not a greedy curve (deploy/curve.sh's header env_steps,updates,crash_percent,...)");
  for (size_t i = 1; i < rows.size(); ++i) {
    if (rows[i].size() < 6) throw std::runtime_error(path + ": line " + std::to_string(i + 1) + " has fewer than 6 fields");
    CurvePoint p;
    double dt_lo = 0, dt_hi = 0;
    double* fields[] = {&p.env_steps, &p.updates, &p.c, &p.c_lo, &p.c_hi, &p.dt, &dt_lo, &dt_hi, &p.episodes};
    const size_t known = rows[0].size() >= 9 && rows[0][6] == "dt_lo" && rows[0][7] == "dt_hi" && rows[0][8] == "episodes" ? 9 : 6;
    if (rows[i].size() < known) throw std::runtime_error(path + ": line " + std::to_string(i + 1) + " has fewer than " + std::to_string(known) + " fields");
    for (size_t k = 0; k < known; ++k) {
      char* end = nullptr;
      *fields[k] = std::strtod(rows[i][k].c_str(), &end);
      if (rows[i][k].empty() || *end != '\0' || !std::isfinite(*fields[k]))
        throw std::runtime_error(path + ": line " + std::to_string(i + 1) + ": '" + rows[i][k] + "' is not a number");
    }
    if (p.episodes >= 1) {
      const double q = std::clamp(p.c / 100.0, 0.0, 1.0);
      p.c_se = 100.0 * std::sqrt(q * (1 - q) / p.episodes);
      p.dt_se = std::max(0.0, dt_hi - dt_lo) / (2 * 1.96);
    }
    c->curve.push_back(p);
  }
  std::sort(c->curve.begin(), c->curve.end(),
            [](const CurvePoint& a, const CurvePoint& b) { return std::tie(a.env_steps, a.updates) < std::tie(b.env_steps, b.updates); });
}

/// FILE: field 'PATH' ...: the error a bad record gives (no raw type_error reaches the user).
[[noreturn]] void bad_field(const std::string& file, const std::string& field, const std::string& what) {
  throw std::runtime_error(file + ": field '" + field + "' " + what);
}

/// The record's field at `a` (or `a`.`b`) is a number in [lo, hi]; `required`: it must be there.
void check_number(const json& r, const std::string& file, const std::string& a, const std::string& b, double lo, double hi,
                  bool required) {
  const std::string name = b.empty() ? a : a + "." + b;
  const json* v = r.contains(a) ? &r.at(a) : nullptr;
  if (v && !b.empty()) v = v->is_object() && v->contains(b) ? &v->at(b) : nullptr;
  if (!v) {
    if (required) bad_field(file, name, "is missing");
    return;
  }
  if (!v->is_number() || !(v->get<double>() >= lo && v->get<double>() <= hi))
    bad_field(file, name, "must be a number in [" + fmt("%g", lo) + ", " + fmt("%g", hi) + "], not " + v->dump().substr(0, 40));
}

/// Whether `v` has one of the schema's types ("a|b"; integer: a number without a fraction).
bool fits_type(const json& v, const std::string& types) {
  std::stringstream in(types);
  for (std::string t; std::getline(in, t, '|');) {
    if ((t == "string" && v.is_string()) || (t == "boolean" && v.is_boolean()) || (t == "object" && v.is_object()) ||
        (t == "array" && v.is_array()) || (t == "null" && v.is_null()) || (t == "number" && v.is_number()) ||
        (t == "integer" && (v.is_number_integer() || (v.is_number_float() && std::floor(v.get<double>()) == v.get<double>()))))
      return true;
  }
  return false;
}

/// The record against deploy/config/experiment/record.schema.json, the fields' one statement that
/// the writer (deploy/lib/experiment.py) checks too: a missing required key or a wrong type is an
/// error naming the file and the field.
void check_schema(const json& r, const std::string& file) {
  static const json schema = read_json(FORESIGHT_RECORD_SCHEMA);
  for (const char* name : {"record", "train", "eval"}) {
    const bool top = std::string(name) == "record";
    if (!top && (!r.contains(name) || !r.at(name).is_object())) bad_field(file, name, "must be an object");
    const json& obj = top ? r : r.at(name);
    const json& spec = schema.at("objects").at(name);
    for (const char* part : {"required", "optional"}) {
      const json keys = spec.value(part, json::object());  // (kept: items() of a temporary would dangle)
      for (const auto& [key, types] : keys.items()) {
        const std::string field = top ? key : std::string(name) + "." + key;
        if (!obj.contains(key)) {
          if (std::string(part) == "required") bad_field(file, field, "is missing");
          continue;
        }
        if (!fits_type(obj.at(key), types.get<std::string>()))
          bad_field(file, field, "must be " + types.get<std::string>() + ", not " + obj.at(key).dump().substr(0, 40));
      }
    }
  }
}

/// Reads a cell from its directory: record.json and the per-episode results it names. A missing
/// or malformed file, a field of the wrong type or range, a record that claims another cell or
/// names another cell's results, or one that does not match its episodes, is an error naming the
/// file and the field.
Cell read_cell(const std::string& dir) {
  Cell c;
  c.dir = dir;
  const std::string rpath = dir + "/record.json";
  c.record = read_json(rpath);
  const json& r = c.record;
  if (!r.is_object()) throw std::runtime_error(rpath + ": not a cell record (not a JSON object)");
  check_schema(r, rpath);  // the types; the ranges and the links between the files below
  check_number(r, rpath, "seed", "", 0, 1e6, false);
  c.id = r.at("cell").get<std::string>();
  c.approach = r.at("approach").get<std::string>();
  c.scenario = r.at("scenario").get<std::string>();
  c.behaviour = r.at("behaviour").get<std::string>();
  c.seed = static_cast<int>(r.value("seed", 0.0));
  const std::string folder = fs::path(dir).filename().string();
  if (c.id != folder) bad_field(rpath, "cell", "says '" + c.id + "' but the record is in cells/" + folder);
  const std::string expected = c.approach + "__" + c.scenario + "__" + c.behaviour + (c.seed ? "__seed" + std::to_string(c.seed) : "");
  if (c.id != expected)
    bad_field(rpath, "cell", "'" + c.id + "' is not its approach__scenario__behaviour[__seedN] (" + expected + ")");
  check_number(r, rpath, "train", "updates", 0, 1e15, true);
  check_number(r, rpath, "train", "train_s", 0, 1e9, true);
  check_number(r, rpath, "train", "episodes", 0, 1e12, false);
  check_number(r, rpath, "train", "runs", 0, 1e6, false);
  check_number(r, rpath, "train", "killed_runs", 0, 1e6, false);
  check_number(r, rpath, "eval", "n", 1, 1e9, true);
  check_number(r, rpath, "wall_s", "", 0, 1e9, false);
  check_number(r, rpath, "finished_unix", "", 0, 1e11, false);
  const std::string efile = r.value("episodes_file", std::string("eval.json"));
  if (efile.empty() || efile.find('/') != std::string::npos || efile == "." || efile == "..")
    bad_field(rpath, "episodes_file", "must name a file in the cell's own folder, not '" + efile + "'");
  read_episodes(&c, dir + "/" + efile, static_cast<long>(r.at("eval").at("n").get<double>()));
  if (r.contains("curve_file")) {
    read_curve(&c, dir + "/" + r.at("curve_file").get<std::string>());
  }
  return c;
}

/// The look-ahead an evaluation (foresight-eval's or merged) names: "off" without a prioritizer, "?"
/// when it does not say.
std::string look_ahead_in(const json& e) {
  if (!e.is_object()) return "?";
  if (e.contains("look_ahead") && e["look_ahead"].is_string()) return e["look_ahead"].get<std::string>();
  if (e.contains("safety") && e["safety"].is_boolean() && !e["safety"].get<bool>()) return "off";
  if (e.contains("safety_config") && e["safety_config"].is_object()) return e["safety_config"].value("look_ahead", std::string("?"));
  return "?";
}

/// OUT/references/S__B/*/eval.json: always-IDLE under each prioritizer, each untrained network.
void read_references(Experiment* x, const std::string& scenario, const std::string& behaviour) {
  const fs::path dir = fs::path(x->dir) / "references" / (scenario + "__" + behaviour);
  if (!fs::is_directory(dir)) return;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (!e.is_directory() || !fs::exists(e.path() / "eval.json")) continue;
    Cell c;
    c.approach = name, c.scenario = scenario, c.behaviour = behaviour, c.dir = e.path().string();
    read_episodes(&c, (e.path() / "eval.json").string(), -1);
    if (c.look_ahead == "?" && fs::exists(e.path() / "eval_w0.json")) c.look_ahead = look_ahead_in(read_json((e.path() / "eval_w0.json").string()));
    x->references[scenario + "__" + behaviour + "/" + name] = c;
  }
}

/// Always-IDLE on a scenario's seeds (OUT/baselines/S__B/eval.json), or nothing.
std::optional<Cell> read_baseline(const std::string& dir, const std::string& scenario, const std::string& behaviour) {
  const std::string path = dir + "/baselines/" + scenario + "__" + behaviour + "/eval.json";
  if (!fs::exists(path)) return std::nullopt;
  Cell c;
  c.approach = "idle", c.scenario = scenario, c.behaviour = behaviour;
  read_episodes(&c, path, -1);
  return c;
}

void summarise(Cell* c) {
  c->c_ci = stats::wilson(c->crashed, c->n);
  c->dt = stats::mean_sd(c->dts);
  c->dt_ci = stats::mean_interval(c->dt);
}

void read_episodes(Cell* cp, const std::string& epath, long expected) {
  Cell& c = *cp;
  const json ev = read_json(epath);
  if (!ev.is_object() || !ev.contains("episodes") || !ev.at("episodes").is_array())
    throw std::runtime_error(epath + ": malformed per-episode results (no list 'episodes')");
  for (const json& e : ev.at("episodes")) {
    const std::string where = "episodes[" + std::to_string(c.n) + "].";
    if (!e.is_object()) bad_field(epath, "episodes[" + std::to_string(c.n) + "]", "must be an object");
    for (const char* k : {"crashed", "av_crash", "hv_only_crash"})
      if (!e.contains(k) || !e.at(k).is_boolean()) bad_field(epath, where + k, "must be true or false");
    if (!e.contains("dt_av") || !e.at("dt_av").is_number() || !std::isfinite(e.at("dt_av").get<double>()))
      bad_field(epath, where + "dt_av", "must be a finite number");
    ++c.n;
    c.crashed += e.at("crashed").get<bool>();
    c.av_crash += e.at("av_crash").get<bool>();
    c.hv_only += e.at("hv_only_crash").get<bool>();
    c.dts.push_back(e.at("dt_av").get<double>());
  }
  if (expected >= 0 && c.n != expected)
    throw std::runtime_error(epath + ": " + std::to_string(c.n) + " episodes, its record says " + std::to_string(expected));
  c.look_ahead = look_ahead_in(ev);
  summarise(&c);
}

/// Whether two evaluations had the same episodes with the same outcomes (crashes, every DT).
bool same_outcomes(const Cell& a, const Cell& b) {
  return a.n == b.n && a.crashed == b.crashed && a.av_crash == b.av_crash && a.hv_only == b.hv_only && a.dts == b.dts;
}

/// The seeds of one approach x scenario x behaviour as one cell: their episodes together.
Cell pool(const std::vector<const Cell*>& seeds) {
  Cell p = *seeds.front();
  p.seeds = static_cast<int>(seeds.size());
  for (size_t i = 1; i < seeds.size(); ++i) {
    const Cell& c = *seeds[i];
    p.n += c.n, p.crashed += c.crashed, p.av_crash += c.av_crash, p.hv_only += c.hv_only;
    p.dts.insert(p.dts.end(), c.dts.begin(), c.dts.end());
  }
  summarise(&p);
  return p;
}

Experiment read_experiment(const std::string& dir) {
  Experiment x;
  x.dir = dir;
  const std::string plan_path = dir + "/experiment.json";
  if (!fs::exists(plan_path)) throw std::runtime_error(plan_path + " does not exist: not an experiment directory (deploy/experiment.sh --out)");
  x.plan = read_json(plan_path);
  std::vector<std::string> planned;
  try {
    planned = x.plan.at("cells").get<std::vector<std::string>>();
  } catch (const json::exception& e) {
    throw std::runtime_error(plan_path + ": no list of cells (" + e.what() + ")");
  }
  std::set<std::string> planned_once;
  for (const std::string& id : planned) {
    if (!planned_once.insert(id).second) throw std::runtime_error(plan_path + ": cell '" + id + "' is listed twice");
    const std::string d = dir + "/cells/" + id;
    if (!fs::exists(d + "/record.json")) {
      x.missing.push_back(id);
      continue;
    }
    x.cells.push_back(read_cell(d));
  }
  std::set<std::pair<std::string, std::string>> seen;
  std::set<std::tuple<std::string, std::string, std::string>> pooled;
  for (const Cell& c : x.cells) {
    if (pooled.insert({c.approach, c.scenario, c.behaviour}).second) x.pooled.push_back(pool(x.seeds_of(c.approach, c.scenario, c.behaviour)));
    if (!seen.insert({c.scenario, c.behaviour}).second) continue;
    if (auto b = read_baseline(dir, c.scenario, c.behaviour)) x.baselines.push_back(*b);
    read_references(&x, c.scenario, c.behaviour);
  }
  for (const Cell& p : x.pooled) {
    std::vector<const Cell*> own;
    for (const Cell* c : x.seeds_of(p.approach, p.scenario, p.behaviour))
      if (const Cell* o = x.reference(p.scenario, p.behaviour, "idle_own_" + c->id)) own.push_back(o);
    if (own.empty() || own.size() != static_cast<size_t>(p.seeds)) continue;
    // The same episodes with the same outcomes (the seeds' prioritizers decided alike: hpn-gp reads
    // no HPN weights since c0dcc9c) are one measurement: pooled once, not as independent episodes.
    std::vector<const Cell*> distinct;
    for (const Cell* o : own) {
      const bool repeat = std::any_of(distinct.begin(), distinct.end(), [o](const Cell* d) { return same_outcomes(*d, *o); });
      if (!repeat) distinct.push_back(o);
    }
    x.own_prioritizer[p.approach + "/" + p.scenario + "__" + p.behaviour] = pool(distinct);
  }
  return x;
}

const Cell* Experiment::find(const std::string& a, const std::string& s, const std::string& b) const {
  for (const Cell& c : a == "idle" ? baselines : pooled) {
    if (c.approach == a && c.scenario == s && c.behaviour == b) return &c;
  }
  return nullptr;
}

std::vector<const Cell*> Experiment::seeds_of(const std::string& a, const std::string& s, const std::string& b) const {
  std::vector<const Cell*> out;
  for (const Cell& c : cells) {
    if (c.approach == a && c.scenario == s && c.behaviour == b) out.push_back(&c);
  }
  std::sort(out.begin(), out.end(), [](const Cell* p, const Cell* q) { return p->seed < q->seed; });
  return out;
}

const Cell* Experiment::reference(const std::string& s, const std::string& b, const std::string& name) const {
  const auto it = references.find(s + "__" + b + "/" + name);
  return it == references.end() ? nullptr : &it->second;
}

std::vector<std::pair<std::string, std::string>> blocks(const Report& r) {
  std::vector<std::pair<std::string, std::string>> out;
  for (const auto& s : r.scenarios) out.push_back({s, "mixed"});
  for (const auto& b : kSweep) {
    if (b == "mixed") continue;
    for (const Cell& c : r.x.pooled) {
      if (c.scenario == "merge" && c.behaviour == b) {
        out.push_back({"merge", b});
        break;
      }
    }
  }
  return out;
}

std::string c_cell(const Cell* c) {
  if (!c) return "–";
  return fmt("%.1f", c->c()) + fmt(" (%.1f–%.1f)", 100 * c->c_ci.lo, 100 * c->c_ci.hi);
}
std::string dt_cell(const Cell* c) {
  if (!c) return "–";
  return fmt("%.0f", c->dt.mean) + fmt(" (%.0f–%.0f)", c->dt_ci.lo, c->dt_ci.hi);
}

/// Ranks 1..n by value, lowest first; ties share the mean rank.
std::vector<double> ranks(const std::vector<double>& v) {
  std::vector<double> r(v.size());
  for (size_t i = 0; i < v.size(); ++i) {
    double less = 0, equal = 0;
    for (size_t j = 0; j < v.size(); ++j) {
      if (v[j] < v[i]) ++less;
      if (v[j] == v[i]) ++equal;
    }
    r[i] = less + (equal + 1) / 2.0;
  }
  return r;
}

/// Kendall's tau-b of two orderings (pairs tied in either are left out of the concordance count).
double kendall_tau(const std::vector<double>& a, const std::vector<double>& b) {
  double conc = 0, disc = 0, ta = 0, tb = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    for (size_t j = i + 1; j < a.size(); ++j) {
      const double da = a[i] - a[j], db = b[i] - b[j];
      if (da == 0 && db == 0) continue;
      if (da == 0) {
        ++ta;
      } else if (db == 0) {
        ++tb;
      } else if ((da > 0) == (db > 0)) {
        ++conc;
      } else {
        ++disc;
      }
    }
  }
  const double d = std::sqrt((conc + disc + ta) * (conc + disc + tb));
  return d > 0 ? (conc - disc) / d : NAN;
}

// ---- sections ----------------------------------------------------------------------------------

double paper_c(const Report& r, const std::string& a, const std::string& s) {
  if (!r.paper.contains("approaches") || !r.paper["approaches"].contains(a)) return NAN;
  const auto& ss = r.paper["scenarios"];
  for (size_t i = 0; i < ss.size(); ++i) {
    if (ss[i] == s) return r.paper["approaches"][a][i].get<double>();
  }
  return NAN;
}

void header(Report& r) {
  const Experiment& x = r.x;
  std::set<std::string> versions;
  double wall = 0;
  double first = INFINITY, last = 0;
  for (const Cell& c : x.cells) {
    versions.insert(c.record.value("code_version", std::string("?")));
    wall += c.record.value("wall_s", 0.0);
    const double f = c.record.value("finished_unix", 0.0);
    first = std::min(first, f), last = std::max(last, f);
  }
  std::string command;
  try {
    command = read_text(x.dir + "/command.txt");
    while (!command.empty() && (command.back() == '\n' || command.back() == ' ')) command.pop_back();
  } catch (const std::runtime_error&) {
    command = "bash deploy/experiment.sh --out " + x.dir;
  }
  const json& b = x.plan.value("budget_contents", json::object());
  auto& md = r.md;
  md << "# Results: the paper's comparison on our simulator\n\n"
     << "Generated by `foresight-report` from the cell records in `" << x.dir << "/cells/*/record.json` (and each cell's\n"
     << "`eval.json`, the per-episode results the intervals are computed from). Reproduce:\n\n"
     << "    " << command << "\n"
     << "    " << r.command << "\n\n"
     << "- **Budget** `" << x.plan.value("budget", std::string("?")) << "`: " << b.value("description", std::string()) << "\n"
     << "- **Cells**: " << x.cells.size() << " recorded";
  if (!x.missing.empty()) {
    md << ", **" << x.missing.size() << " not finished** (";
    for (size_t i = 0; i < x.missing.size(); ++i) md << (i ? ", " : "") << "`" << x.missing[i] << "`";
    md << ")";
  }
  md << "; code version" << (versions.size() > 1 ? "s " : " ");
  bool comma = false;
  for (const auto& v : versions) md << (comma ? ", " : "") << "`" << v << "`", comma = true;
  md << ".\n";
  const long eps = b.contains("eval") ? b["eval"].value("episodes", 0L) : 0L;
  md << "- **Evaluation**: " << eps << " greedy episodes per cell on the held-out seeds "
     << (b.contains("eval") ? b["eval"].value("seed", 0L) : 0L) << "–" << (b.contains("eval") ? b["eval"].value("seed", 0L) + eps - 1 : 0)
     << " (the same for every cell; training episodes use the actors' own seeds), each approach with the safety\n"
     << "  prioritizer it trained with. C: share of episodes with any crash, with its 95 % Wilson interval; DT: the\n"
     << "  AVs' mean distance travelled [m] with mean ± 1.96 s/√n.\n";
  if (!x.cells.empty()) {
    std::vector<double> walls;
    for (const Cell& c : x.cells) walls.push_back(c.record.value("wall_s", 0.0));
    std::sort(walls.begin(), walls.end());
    md << "- **Time**: " << fmt("%.1f", wall / 3600) << " h of cell wall time in all, median " << fmt("%.0f", walls[walls.size() / 2])
       << " s per cell (" << fmt("%.0f", walls.front()) << "–" << fmt("%.0f", walls.back()) << " s), training and evaluation; per approach below.\n";
  }
  md << "\n";
}

/// The rest of a table's header after "| approach |": a column per scenario, then the rule.
void scenario_columns(Report& r) {
  for (const auto& s : r.scenarios) r.md << " " << s << " |";
  r.md << "\n|---|";
  for (size_t i = 0; i < r.scenarios.size(); ++i) r.md << "---|";
  r.md << "\n";
}

/// A row of one figure per scenario (mixed drivers): `label`, then `cell(find(approach, s))`.
void scenario_row(Report& r, const std::string& label, const std::string& approach, std::string (*cell)(const Cell*)) {
  r.md << "| " << label << " |";
  for (const auto& s : r.scenarios) r.md << " " << cell(r.x.find(approach, s, "mixed")) << " |";
  r.md << "\n";
}

void table_iii(Report& r) {
  auto& md = r.md;
  md << "## Table III: C (%) under mixed human drivers\n\n"
     << "Ours: C (%) with its 95 % interval. The paper's figure below each of ours, in *italics*.\n\n| approach |";
  scenario_columns(r);
  for (const auto& a : r.approaches) {
    scenario_row(r, name_of(a), a, c_cell);
    md << "| *paper* |";
    for (const auto& s : r.scenarios) {
      const double p = paper_c(r, a, s);
      md << " " << (std::isfinite(p) ? "*" + fmt("%.2f", p) + "*" : std::string("–")) << " |";
    }
    md << "\n";
  }
  if (!r.x.baselines.empty()) scenario_row(r, "always-IDLE, no prioritizer (reference)", "idle", c_cell);
  md << "\n### DT (m) under mixed human drivers\n\nThe paper gives DT only in its merge figure (no table).\n\n| approach |";
  scenario_columns(r);
  for (const auto& a : r.approaches) scenario_row(r, name_of(a), a, dt_cell);
  if (!r.x.baselines.empty()) scenario_row(r, "always-IDLE, no prioritizer (reference)", "idle", dt_cell);
  md << "\n### Training behind each cell\n\nPer approach, over all its cells (the merge sweep's included): training episodes, updates "
        "and wall time per cell (training and evaluation), medians and ranges.\n\n"
        "| approach | cells | episodes | updates | runs (killed) | wall per cell (s) |\n|---|---|---|---|---|---|\n";
  for (const auto& a : r.approaches) {
    std::vector<double> eps, upd, wall;
    long runs = 0, killed = 0;
    for (const Cell& c : r.x.cells) {
      if (c.approach != a) continue;
      const json& t = c.record["train"];
      eps.push_back(t.value("episodes", 0.0));
      upd.push_back(t.value("updates", 0.0));
      wall.push_back(c.record.value("wall_s", 0.0));
      runs += t.value("runs", 0L);
      killed += t.value("killed_runs", 0L);
    }
    if (eps.empty()) continue;
    auto med = [](std::vector<double> v) {
      std::sort(v.begin(), v.end());
      return fmt("%.0f", v[v.size() / 2]) + fmt(" (%.0f–%.0f)", v.front(), v.back());
    };
    md << "| " << name_of(a) << " | " << eps.size() << " | " << med(eps) << " | " << med(upd) << " | " << runs << " ("
       << killed << ") | " << med(wall) << " |\n";
  }
  md << "\n";
}

void order(Report& r) {
  auto& md = r.md;
  md << "## The approaches' order against the paper's, cell by cell\n\n"
     << "Rank 1 = the lowest C in that scenario (ties share a mean rank); ours / the paper's. A **bold** rank differs\n"
     << "from the paper's. In brackets: how many other approaches' C intervals overlap this cell's in our results\n"
     << "(overlapping intervals: the order between them is not resolved by " << (r.x.cells.empty() ? 0 : r.x.cells[0].n)
     << " episodes).\n\n| approach |";
  scenario_columns(r);
  std::map<std::string, std::vector<double>> ours_rank, paper_rank;
  std::map<std::string, std::vector<int>> overlaps;
  std::vector<std::string> taus;
  int same = 0, total = 0;
  for (const auto& s : r.scenarios) {
    std::vector<double> ov, pv;
    std::vector<const Cell*> cs;
    for (const auto& a : r.approaches) {
      const Cell* c = r.x.find(a, s, "mixed");
      cs.push_back(c);
      ov.push_back(c ? c->c() : NAN);
      pv.push_back(paper_c(r, a, s));
    }
    bool complete = true;
    for (size_t i = 0; i < ov.size(); ++i) complete = complete && std::isfinite(ov[i]) && std::isfinite(pv[i]);
    if (!complete) continue;
    ours_rank[s] = ranks(ov), paper_rank[s] = ranks(pv);
    for (size_t i = 0; i < cs.size(); ++i) {
      int k = 0;
      for (size_t j = 0; j < cs.size(); ++j) {
        if (i != j && cs[i]->c_ci.lo <= cs[j]->c_ci.hi && cs[j]->c_ci.lo <= cs[i]->c_ci.hi) ++k;
      }
      overlaps[s].push_back(k);
      ++total;
      same += ours_rank[s][i] == paper_rank[s][i];
    }
    taus.push_back(s + " " + fmt("%+.2f", kendall_tau(ov, pv)));
  }
  for (size_t i = 0; i < r.approaches.size(); ++i) {
    md << "| " << name_of(r.approaches[i]) << " |";
    for (const auto& s : r.scenarios) {
      if (!ours_rank.count(s)) {
        md << " – |";
        continue;
      }
      const double o = ours_rank[s][i], p = paper_rank[s][i];
      const std::string os = fmt(o == std::floor(o) ? "%.0f" : "%.1f", o);
      md << " " << (o != p ? "**" + os + "**" : os) << " / " << fmt("%.0f", p) << " (" << overlaps[s][i] << ") |";
    }
    md << "\n";
  }
  r.order_same = same, r.order_total = total;
  md << "\nSame rank as the paper in " << same << " of " << total << " cells. Kendall's τ between our order and the paper's per "
     << "scenario (1: the same order, 0: unrelated, −1: reversed): ";
  for (size_t i = 0; i < taus.size(); ++i) md << (i ? ", " : "") << taus[i];
  md << ".\n\n";
}

void sweep_figure(Report& r) {
  auto& md = r.md;
  const std::string scenario = "merge";
  std::vector<plot::Series> cs, dts;
  int k = 0;
  bool any = false;
  std::vector<std::string> rows = r.approaches;
  if (!r.x.baselines.empty()) rows.push_back("idle");  // the reference: always-IDLE, no prioritizer
  const int n = static_cast<int>(rows.size());
  md << "## Merge under conservative, aggressive and mixed drivers (the paper's comparison figure)\n\n| approach |";
  for (const auto& b : kSweep) md << " C (%) " << b << " |";
  for (const auto& b : kSweep) md << " DT (m) " << b << " |";
  md << "\n|---|---|---|---|---|---|---|\n";
  for (const auto& a : rows) {
    plot::Series c{name_of(a), {}, {}, false, k}, d{"", {}, {}, false, k};
    c.points_only = d.points_only = true;
    md << "| " << name_of(a) << " |";
    std::string dt_cols;
    for (size_t i = 0; i < kSweep.size(); ++i) {
      const Cell* cell = r.x.find(a, scenario, kSweep[i]);
      md << " " << c_cell(cell) << " |";
      dt_cols += " " + dt_cell(cell) + " |";
      if (!cell) continue;
      any = true;
      const double x = static_cast<double>(i) + 0.5 * (k - (n - 1) / 2.0) / std::max(1, n);  // side by side
      c.x.push_back(x), c.y.push_back(cell->c()), c.y_lo.push_back(100 * cell->c_ci.lo), c.y_hi.push_back(100 * cell->c_ci.hi);
      d.x.push_back(x), d.y.push_back(cell->dt.mean), d.y_lo.push_back(cell->dt_ci.lo), d.y_hi.push_back(cell->dt_ci.hi);
    }
    md << dt_cols << "\n";
    cs.push_back(c), dts.push_back(d);
    ++k;
  }
  if (!any) {
    md << "\nNo merge cells recorded.\n\n";
    return;
  }
  plot::Panel top{"merge: C (%) with 95 % intervals", "human drivers", "C [%]", cs, true};
  plot::Panel bottom{"merge: DT (m) with 95 % intervals", "human drivers", "DT [m]", dts, false};
  top.x_categories = bottom.x_categories = kSweep;
  const std::string png = r.img_dir + "/results_merge_behaviours.png";
  plot::write_png(png, {top, bottom}, 1, 820, 360);
  md << "\n![C and DT on merge by behaviour](" << r.img_rel << "/results_merge_behaviours.png)\n\n";
}

void learning_curves(Report& r) {
  std::vector<plot::Panel> panels;
  for (const auto& s : r.scenarios) {
    plot::Panel p{s + ": C (%) per block of training episodes", "training time [s]", "C [%]", {}, true};
    p.y_min = 0, p.y_max = 100;
    p.x_from_zero = true;
    int k = 0;
    for (const auto& a : r.approaches) {
      const Cell* c = r.x.find(a, s, "mixed");
      ++k;
      if (!c) continue;
      std::ifstream in(c->dir + "/episodes.csv");
      if (!in) continue;
      std::string line;
      std::getline(in, line);
      std::vector<std::pair<double, double>> rows;  // time, crashed
      while (std::getline(in, line)) {
        std::stringstream ss(line);
        std::string cell;
        std::vector<double> v;
        while (std::getline(ss, cell, ',')) v.push_back(std::atof(cell.c_str()));
        if (v.size() >= 6) rows.push_back({v[0], v[5]});
      }
      if (rows.size() < 4) continue;
      std::sort(rows.begin(), rows.end());
      plot::Series series{name_of(a), {}, {}, false, k - 1};
      const size_t block = std::max<size_t>(1, rows.size() / 12);
      for (size_t i = 0; i + block <= rows.size(); i += block) {
        double crash = 0;
        for (size_t j = i; j < i + block; ++j) crash += rows[j].second;
        series.x.push_back(rows[i + block - 1].first), series.y.push_back(100.0 * crash / block);
      }
      p.series.push_back(series);
    }
    panels.push_back(p);
  }
  if (panels.empty()) return;
  plot::write_png(r.img_dir + "/results_learning_curves.png", panels, 3, 560, 380);
  r.md << "## Learning curves (mixed drivers)\n\nC (%) of the training episodes (ε-greedy, with the approach's "
          "prioritizer), in about 12 blocks per cell, against the learner's training time (`episodes.csv` of each cell; "
          "`foresight-curve` draws one cell).\n\n![learning curves](" << r.img_rel << "/results_learning_curves.png)\n\n";
}

std::vector<std::vector<std::string>> read_csv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read " + path);
  std::vector<std::vector<std::string>> rows;
  std::string line;
  while (std::getline(in, line)) {
    std::vector<std::string> row;
    std::string cell;
    bool quoted = false;
    for (size_t i = 0; i < line.size(); ++i) {
      const char ch = line[i];
      if (quoted) {
        if (ch == '"' && i + 1 < line.size() && line[i + 1] == '"') {
          cell += '"', ++i;
        } else if (ch == '"') {
          quoted = false;
        } else {
          cell += ch;
        }
      } else if (ch == '"') {
        quoted = true;
      } else if (ch == ',') {
        row.push_back(cell), cell.clear();
      } else {
        cell += ch;
      }
    }
    row.push_back(cell);
    rows.push_back(row);
  }
  return rows;
}

/// H1's first part: which method predicts the kinematics best (pe.csv of deploy/predict-eval.sh).
void h1_pe(Report& r, const std::string& pe) {
  auto& md = r.md;
  const auto rows = read_csv(pe);
  if (rows.empty()) throw std::runtime_error(pe + " is empty");
  const auto& head = rows[0];
  int last = -1, first = -1;
  for (size_t i = 0; i < head.size(); ++i) {
    if (head[i].rfind("pe_", 0) == 0) {
      if (first < 0) first = static_cast<int>(i);
      last = static_cast<int>(i);
    }
  }
  if (last < 0 || head.size() < 3 || head[0] != "scenario" || head[1] != "method")
    throw std::runtime_error(pe + ": not foresight-predict eval's pe.csv (no scenario,method,...,pe_Ns columns)");
  std::map<std::string, std::vector<std::pair<double, std::string>>> at_last, at_first;
  std::vector<std::string> order_s;
  for (size_t i = 1; i < rows.size(); ++i) {
    if (rows[i].size() <= static_cast<size_t>(last)) continue;
    const std::string& s = rows[i][0];
    if (!at_last.count(s)) order_s.push_back(s);
    at_last[s].push_back({std::atof(rows[i][last].c_str()), rows[i][1]});
    at_first[s].push_back({std::atof(rows[i][first].c_str()), rows[i][1]});
  }
  auto horizon = [](const std::string& col) {  // "pe_4s" -> "4 s"
    std::string h = col.substr(3);
    if (!h.empty() && h.back() == 's') h = h.substr(0, h.size() - 1) + " s";
    return h;
  };
  const std::string h_first = horizon(head[first]), h_last = horizon(head[last]);
  md << "From `" << pe << "` (`deploy/predict-eval.sh`; human drivers of each scenario's test split). PE [m] at "
     << h_first << " and " << h_last << ", the best method first:\n\n"
     << "| scenario | best at " << h_last << " | GP-indirect at " << h_last << " (rank) | best at "
     << h_first << " | GP-indirect at " << h_first << " (rank) |\n|---|---|---|---|---|\n";
  int gp_best = 0;
  for (const auto& s : order_s) {
    auto describe = [](std::vector<std::pair<double, std::string>> v, std::string* best) {
      std::sort(v.begin(), v.end());
      *best = v[0].second + " " + fmt("%.2f", v[0].first);
      for (size_t i = 0; i < v.size(); ++i) {
        if (v[i].second == "gp-indirect") return fmt("%.2f", v[i].first) + " (" + std::to_string(i + 1) + " of " + std::to_string(v.size()) + ")";
      }
      return std::string("–");
    };
    std::string bl, bf;
    const std::string gl = describe(at_last[s], &bl), gf = describe(at_first[s], &bf);
    if (bl.rfind("gp-indirect ", 0) == 0) ++gp_best;
    md << "| " << s << " | " << bl << " | " << gl << " | " << bf << " | " << gf << " |\n";
  }
  md << "\n**GP-indirect has the lowest PE at " << h_last << " in " << gp_best << " of " << order_s.size()
     << " scenarios** (the paper: in every one).";
  md << (gp_best == static_cast<int>(order_s.size()) ? " H1's first part holds here.\n\n" : " H1's first part does not hold on our simulator; docs/predictor.md analyses why (heading and speed extrapolation over 4 s).\n\n");
}

/// H1's second part: the history's effect on the VelocityMap prediction along the chain (pre.csv).
void h1_pre(Report& r, const std::string& pre) {
  auto& md = r.md;
  const auto prows = read_csv(pre);
  std::vector<double> with, without;
  std::string with_name, without_name;
  for (size_t i = 1; i < prows.size(); ++i) {
    const auto& row = prows[i];
    if (row.size() < 4) continue;
    std::vector<double> steps;
    for (size_t j = 3; j < prows[0].size() && j < row.size(); ++j) {
      if (prows[0][j].find("_channel") == std::string::npos && prows[0][j].rfind("vm_mse_step", 0) == 0)
        steps.push_back(std::atof(row[j].c_str()));
    }
    if (row[1].rfind("HPN W 1,", 0) == 0) {
      without = steps, without_name = row[1];
    } else if (row[1].rfind("HPN W ", 0) == 0 && with.empty()) {
      with = steps, with_name = row[1];
    }
  }
  if (with.empty() || without.empty() || with.size() != without.size()) {
    md << "PRE: `" << pre << "` has no pair of HPNs with and without history (W 1).\n\n";
    return;
  }
  md << "PRE (VM mean squared error per pixel along the chain, highway test split; `" << pre << "`):\n\n| model |";
  for (size_t i = 0; i < with.size(); ++i) md << " step " << i + 1 << " |";
  md << "\n|---|";
  for (size_t i = 0; i < with.size(); ++i) md << "---|";
  md << "\n| " << with_name << " |";
  for (double v : with) md << " " << fmt("%.5f", v) << " |";
  md << "\n| " << without_name << " |";
  for (double v : without) md << " " << fmt("%.5f", v) << " |";
  md << "\n| history's change |";
  double sum = 0;
  for (size_t i = 0; i < with.size(); ++i) {
    const double ch = 100.0 * (with[i] / without[i] - 1);
    sum += ch;
    md << " " << fmt("%+.1f %%", ch) << " |";
  }
  const double mean = sum / static_cast<double>(with.size());
  md << "\n\n**The history changes PRE by " << fmt("%+.1f %%", mean) << " on average over the chain's steps** (the paper: about −20 %). "
     << (mean <= -15 ? "H1's second part holds here."
         : mean < -5 ? "The direction holds; the size is smaller than the paper's."
         : mean <= 5 ? "Within ±5 %: the history makes no material difference here, and H1's second part is not shown."
                     : "The history makes PRE worse here: H1's second part does not hold.")
     << "\n\n";
}

void h1(Report& r) {
  r.md << "## H1: kinematic prediction (PE) and the history's effect on the VelocityMap prediction (PRE)\n\n";
  const std::string pe = r.predict_dir + "/pe.csv", pre = r.predict_dir + "/highway_pre/pre.csv";
  if (!fs::exists(pe)) {
    r.md << "Not evaluated: `" << pe << "` does not exist. Run `bash deploy/predict-eval.sh` (its output is what this "
         << "section reads) and the report again.\n\n";
    return;
  }
  h1_pe(r, pe);
  if (!fs::exists(pre)) {
    r.md << "PRE: `" << pre << "` does not exist (predict-eval's HPN step did not run).\n\n";
    return;
  }
  h1_pre(r, pre);
}

struct Diff {
  double d, lo, hi;
};
/// VFN+P minus VFN: C in percentage points (Wald interval of a difference of shares), DT in m.
Diff c_diff(const Cell& p, const Cell& v) {
  const double a = p.c() / 100, b = v.c() / 100;
  const double se = std::sqrt(a * (1 - a) / p.n + b * (1 - b) / v.n);
  return {100 * (a - b), 100 * (a - b - stats::kZ95 * se), 100 * (a - b + stats::kZ95 * se)};
}
Diff dt_diff(const Cell& p, const Cell& v) {
  const double se = std::sqrt(p.dt.sd * p.dt.sd / p.n + v.dt.sd * v.dt.sd / v.n);
  const double d = p.dt.mean - v.dt.mean;
  return {d, d - stats::kZ95 * se, d + stats::kZ95 * se};
}

void h2(Report& r) {
  auto& md = r.md;
  md << "## H2: does prediction (VFN+P) lower C and raise DT against the VFN?\n\n"
     << "VFN+P minus VFN per cell, with 95 % intervals of the difference (C: Wald, in percentage points; DT: normal).\n"
     << "An interval that excludes 0 is marked ✔ (in H2's direction) or ✘ (against it).\n\n"
     << "| scenario | drivers | C VFN+P | C VFN | ΔC (pp) | ΔDT (m) |\n|---|---|---|---|---|---|\n";
  int better_c = 0, worse_c = 0, cells = 0, better_dt = 0, worse_dt = 0;
  std::vector<std::pair<std::string, std::string>> list;
  for (const auto& s : r.scenarios) list.push_back({s, "mixed"});
  for (const auto& b : kSweep) {
    if (b != "mixed") list.push_back({"merge", b});
  }
  for (const auto& [s, b] : list) {
    const Cell* p = r.x.find("vfn-p", s, b);
    const Cell* v = r.x.find("vfn", s, b);
    if (!p || !v) continue;
    ++cells;
    const Diff dc = c_diff(*p, *v), dd = dt_diff(*p, *v);
    const std::string mc = dc.hi < 0 ? " ✔" : dc.lo > 0 ? " ✘" : "";
    const std::string mdt = dd.lo > 0 ? " ✔" : dd.hi < 0 ? " ✘" : "";
    better_c += dc.hi < 0, worse_c += dc.lo > 0, better_dt += dd.lo > 0, worse_dt += dd.hi < 0;
    md << "| " << s << " | " << b << " | " << c_cell(p) << " | " << c_cell(v) << " | " << fmt("%+.1f", dc.d)
       << fmt(" (%+.1f, ", dc.lo) << fmt("%+.1f)", dc.hi) << mc << " | " << fmt("%+.0f", dd.d) << fmt(" (%+.0f, ", dd.lo)
       << fmt("%+.0f)", dd.hi) << mdt << " |\n";
  }
  if (cells == 0) {
    md << "\nNo cell has both VFN+P and VFN.\n\n";
    return;
  }
  md << "\nOf " << cells << " cells, VFN+P has a lower C than the VFN beyond the interval in " << better_c << ", a higher one in "
     << worse_c << ", neither in " << cells - better_c - worse_c << "; DT: higher in " << better_dt << ", lower in " << worse_dt
     << ". " << (better_c > worse_c && better_c * 2 >= cells ? "H2 holds in most cells at this budget." : "H2 is not shown at this budget.")
     << "\n\n";
}

void discussion(Report& r, const std::string& notes_path) {
  auto& md = r.md;
  md << "## Where our results differ from the paper's, and why\n\n";
  // HV-only crashes: C counts every crash, also those without an AV
  md << "**Crashes without an AV count in C.** The share of evaluation episodes whose only crashes are between human "
        "drivers (or a human driver and an obstacle), median over the approaches' mixed cells:";
  for (const auto& s : r.scenarios) {
    std::vector<double> v;
    for (const auto& a : r.approaches) {
      if (const Cell* c = r.x.find(a, s, "mixed")) v.push_back(100.0 * c->hv_only / std::max(1L, c->n));
    }
    if (v.empty()) continue;
    std::sort(v.begin(), v.end());
    md << " " << s << " " << fmt("%.1f %%", v[v.size() / 2]) << ";";
  }
  md << " they count in every approach's C, and how many there are depends on how the AVs drive (docs/scenarios.md "
        "measures them with careful IDM AVs).\n\n";
  // budget
  std::vector<double> eps;
  for (const Cell& c : r.x.cells) eps.push_back(c.record["train"].value("episodes", 0.0));
  if (!eps.empty()) {
    std::sort(eps.begin(), eps.end());
    md << "**Budget.** A cell trained on a median of " << fmt("%.0f", eps[eps.size() / 2]) << " episodes ("
       << fmt("%.0f", eps.front()) << "–" << fmt("%.0f", eps.back()) << "); the paper trains 15,000 per cell, "
       << fmt("%.0f", 15000.0 / std::max(1.0, eps[eps.size() / 2])) << "× more.\n\n";
  }
  if (!r.x.cells.empty()) {
    const json& obs = r.x.cells[0].record.value("observation", json::object());
    md << "**Observations.** The cells use the observation preset `" << obs.value("preset", std::string("default"))
       << "` of the base config (docs/observations.md: a CPU-scale VelocityMap, smaller than the paper's), and the "
       << "scenarios' traffic as configured in docs/scenarios.md (vehicle counts and spawn density of highway-env's "
       << "defaults unless set).\n\n";
  }
  if (!notes_path.empty()) {
    // hand-written text explains causes only (the verdicts are computed above) and says which run
    // it was written for: its first line names the code version
    const std::string notes = read_text(notes_path);
    const std::string first = notes.substr(0, notes.find('\n'));
    if (first.find("code version") == std::string::npos)
      std::fprintf(stderr, "report: warning: %s: its first line does not name the code version it was written for\n", notes_path.c_str());
    md << "*Hand-written notes (`" << fs::path(notes_path).filename().string() << "`): causes, not verdicts.*\n\n" << notes;
    if (md.str().back() != '\n') md << "\n";
  }
}

int run(const std::string& dir, const std::string& out, std::string img_dir, const std::string& paper_path,
        const std::string& predict_dir, const std::string& notes, const std::string& command) {
  const Experiment x = read_experiment(dir);
  if (x.cells.empty()) throw std::runtime_error(dir + ": no cell has finished (no cells/*/record.json)");
  Report r{x, read_json(paper_path), "", "", predict_dir, {}, {}, {}, command};
  const fs::path out_dir = fs::path(out).parent_path().empty() ? fs::path(".") : fs::path(out).parent_path();
  if (img_dir.empty()) img_dir = (out_dir / "img").string();
  fs::create_directories(img_dir);
  r.img_dir = img_dir;
  r.img_rel = fs::relative(fs::absolute(img_dir), fs::absolute(out_dir)).string();
  // the approaches in the table's order (the paper's), else the budget's; the scenarios in Table III's
  std::vector<std::string> listed;
  if (x.plan.contains("approach_table") && x.plan["approach_table"].contains("approaches")) {
    for (const json& a : x.plan["approach_table"]["approaches"]) {
      listed.push_back(a.at("name").get<std::string>());
      g_names[listed.back()] = a.value("paper_name", listed.back());
    }
  } else {
    listed = x.plan.value("approaches", std::vector<std::string>{});
  }
  for (const auto& a : listed) {
    for (const Cell& c : x.cells) {
      if (c.approach == a) {
        r.approaches.push_back(a);
        break;
      }
    }
  }
  for (const auto& s : r.paper.value("scenarios", std::vector<std::string>{})) {
    for (const Cell& c : x.cells) {
      if (c.scenario == s) {
        r.scenarios.push_back(s);
        break;
      }
    }
  }
  header(r);
  comparison(r);
  greedy_curves(r);
  table_iii(r);
  order(r);
  sweep_figure(r);
  learning_curves(r);
  h1(r);
  h2(r);
  verdicts(r);
  discussion(r, notes);
  r.md << "## Every cell\n\n| cell | hash | code | AV steps | episodes | updates | train (s) | wall (s) | n | C (%) | AV C (%) | HV-only (%) | DT (m) |\n"
          "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const Cell& c : x.cells) {
    const json& t = c.record["train"];
    const std::string steps = t.contains("env_steps") && t["env_steps"].is_number() ? fmt("%.0f", t["env_steps"].get<double>()) : "–";
    r.md << "| `" << c.id << "` | `" << c.record.value("cell_hash", std::string()) << "` | `" << c.record.value("code_version", std::string())
         << "` | " << steps << " | " << t.value("episodes", 0L) << " | " << t.value("updates", 0L) << " | " << fmt("%.0f", t.value("train_s", 0.0)) << " | "
         << fmt("%.0f", c.record.value("wall_s", 0.0)) << " | " << c.n << " | " << fmt("%.1f", c.c()) << " | "
         << fmt("%.1f", 100.0 * c.av_crash / std::max(1L, c.n)) << " | " << fmt("%.1f", 100.0 * c.hv_only / std::max(1L, c.n))
         << " | " << fmt("%.1f", c.dt.mean) << " |\n";
  }
  write_text_atomic(out, r.md.str());
  std::printf("report: %s (%zu cells%s), figures in %s\n", out.c_str(), x.cells.size(),
              x.missing.empty() ? "" : (", " + std::to_string(x.missing.size()) + " not finished").c_str(), img_dir.c_str());
  return 0;
}

}  // namespace foresight::report

int main(int argc, char** argv) {
  using namespace foresight;
  CLI::App app{"Writes the experiment's report (Markdown and PNG figures) from the cell records of deploy/experiment.sh:\n"
               "Table III beside the paper's, DT, 95 % intervals, the order against the paper's, the merge behaviour\n"
               "sweep, learning curves, H1 (from deploy/predict-eval.sh's output) and H2.",
               "foresight-report"};
  std::string dir, out = "docs/results.md", img_dir, paper = FORESIGHT_PAPER_TABLE, predict = "experiments/predictor/eval", notes;
  app.add_option("experiment", dir, "the experiment directory (deploy/experiment.sh --out)")->required()->type_name("DIR");
  app.add_option("--out", out, "the report (default docs/results.md)")->type_name("OUT.md");
  app.add_option("--img-dir", img_dir, "where the PNGs go (default: img/ beside the report)")->type_name("DIR");
  app.add_option("--paper", paper, "the paper's Table III as JSON")->type_name("FILE.json");
  app.add_option("--predict-eval", predict, "deploy/predict-eval.sh's eval directory (pe.csv, highway_pre/pre.csv)")->type_name("DIR");
  app.add_option("--notes", notes, "Markdown appended to the discussion (written after reading the numbers)")->type_name("FILE.md");
  std::string command = "build/actors/foresight-report";
  for (int i = 1; i < argc; ++i) command += std::string(" ") + argv[i];
  return cli::run_cli("foresight-report", app, argc, argv, [&] { return report::run(dir, out, img_dir, paper, predict, notes, command); });
}
