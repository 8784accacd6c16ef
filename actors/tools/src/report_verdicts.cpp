// foresight-report, issue 25: the comparison at equal AV steps beside the references (always-IDLE
// without and under each prioritizer, each approach's untrained network, on the cells' evaluation
// seeds), the training seeds' spread, each block's greedy learning curves, and every sentence that
// judges (who wins, who beats its prioritizer alone, H2 at equal AV steps and at equal updates,
// how many cells beat the paper) computed from the records with its threshold stated.
#include "report_model.hpp"

#include "foresight/common/plot.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <string>
#include <vector>

namespace foresight::report {
namespace {

/// A metric over the training seeds of one approach x scenario x behaviour.
struct Spread {
  double mean = NAN, lo = NAN, hi = NAN;
  int n = 0;
};

Spread spread(const std::vector<double>& v) {
  Spread s;
  s.n = static_cast<int>(v.size());
  if (v.empty()) return s;
  s.lo = *std::min_element(v.begin(), v.end());
  s.hi = *std::max_element(v.begin(), v.end());
  double sum = 0;
  for (double x : v) sum += x;
  s.mean = sum / static_cast<double>(v.size());
  return s;
}

Spread c_spread(const std::vector<const Cell*>& seeds) {
  std::vector<double> v;
  for (const Cell* c : seeds) v.push_back(c->c());
  return spread(v);
}

Spread dt_spread(const std::vector<const Cell*>& seeds) {
  std::vector<double> v;
  for (const Cell* c : seeds) v.push_back(c->dt.mean);
  return spread(v);
}

double train_median(const std::vector<const Cell*>& seeds, const char* key) {
  std::vector<double> v;
  for (const Cell* c : seeds) {
    const json& t = c->record.value("train", json::object());
    if (t.contains(key) && t[key].is_number()) v.push_back(t[key].get<double>());
  }
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

std::string spread_text(const Spread& s, const char* f) {
  if (s.n == 0) return "–";
  std::string t = fmt(f, s.mean);
  if (s.n > 1) t += " [" + fmt(f, s.lo) + "–" + fmt(f, s.hi) + "]";
  return t;
}

/// The prioritizer alone for approach a: always-IDLE under the look-ahead its untrained network ran
/// with (without a prioritizer: always-IDLE without one).
/// The prioritizer alone for approach a: always-IDLE under the prioritizer it trained with. Where
/// that prioritizer uses the cell's own trained HPN (hpn-gp) and every seed has its reference
/// (idle_own_CELL), their pool: the block's idle_hpn-gp reference has an untrained HPN (the chain's
/// persistence), another prioritizer. Otherwise the block's idle_LOOKAHEAD, or without a
/// prioritizer the baseline.
const Cell* prioritizer_alone(const Report& r, const std::string& a, const std::string& s, const std::string& b, std::string* look) {
  const Cell* u = r.x.reference(s, b, "untrained_" + a);
  *look = u ? u->look_ahead : "?";
  if (*look == "off") return r.x.find("idle", s, b);
  const auto own = r.x.own_prioritizer.find(a + "/" + s + "__" + b);
  if (own != r.x.own_prioritizer.end()) return &own->second;
  return r.x.reference(s, b, "idle_" + *look);
}

/// Whether seeds (trained) beat reference ref: C no higher (mean over seeds) and DT higher.
std::string against(const std::vector<const Cell*>& seeds, const Cell* ref, bool* beats) {
  *beats = false;
  if (!ref || seeds.empty()) return "–";
  const Spread c = c_spread(seeds), d = dt_spread(seeds);
  *beats = c.mean <= ref->c() && d.mean > ref->dt.mean;
  if (*beats) return "**yes** (C " + fmt("%.1f", c.mean) + " ≤ " + fmt("%.1f", ref->c()) + ", DT " + fmt("%.0f", d.mean) + " > " + fmt("%.0f", ref->dt.mean) + ")";
  if (c.mean > ref->c()) return "no: C " + fmt("%.1f", c.mean) + " > " + fmt("%.1f", ref->c());
  return "no: DT " + fmt("%.0f", d.mean) + " ≤ " + fmt("%.0f", ref->dt.mean);
}

std::string reference_row(const Cell* c, const std::string& label) {
  if (!c) return "";
  return "| " + label + " | – | – | – | " + c_cell(c) + " | " + dt_cell(c) + " | | |\n";
}

void comparison_block(Report& r, const std::string& s, const std::string& b) {
  auto& md = r.md;
  md << "### " << s << ", " << b << " drivers\n\n"
     << "| policy | seeds | AV steps | updates | C (%) mean [seeds' range] (pooled 95 % CI) | DT (m) mean [seeds' range] (pooled) | "
        "beats its prioritizer alone? | beats its untrained network? |\n|---|---|---|---|---|---|---|---|\n";
  md << reference_row(r.x.find("idle", s, b), "always-IDLE, no prioritizer");
  std::set<std::string> looks;
  for (const auto& a : r.approaches) {
    std::string look;
    prioritizer_alone(r, a, s, b, &look);
    if (look != "off" && looks.insert(look).second) md << reference_row(r.x.reference(s, b, "idle_" + look), "always-IDLE + prioritizer (" + look +
                                                                            (look == "hpn-gp" ? ", untrained HPN: the chain's persistence" : "") + ")");
  }
  for (const auto& a : r.approaches) {
    const auto own = r.x.own_prioritizer.find(a + "/" + s + "__" + b);
    if (own != r.x.own_prioritizer.end())
      md << reference_row(&own->second, "always-IDLE + " + name_of(a) + "'s trained prioritizer (" + own->second.look_ahead +
                                            (own->second.seeds == 1 && r.x.seeds_of(a, s, b).size() > 1
                                                 ? ", each seed's HPN, every one alike: counted once"
                                                 : ", each seed's HPN") +
                                            "; its prioritizer alone)");
  }
  for (const auto& a : r.approaches) {
    std::string look;
    prioritizer_alone(r, a, s, b, &look);
    md << reference_row(r.x.reference(s, b, "untrained_" + a), "untrained " + name_of(a) + (look == "off" ? "" : " + " + look));
  }
  for (const auto& a : r.approaches) {
    const auto seeds = r.x.seeds_of(a, s, b);
    if (seeds.empty()) continue;
    const Cell* pooled = r.x.find(a, s, b);
    std::string look;
    bool beats_p = false, beats_u = false;
    const std::string vs_p = against(seeds, prioritizer_alone(r, a, s, b, &look), &beats_p);
    const std::string vs_u = against(seeds, r.x.reference(s, b, "untrained_" + a), &beats_u);
    md << "| **" << name_of(a) << "** | " << seeds.size() << " | " << fmt("%.0f", train_median(seeds, "env_steps")) << " | "
       << fmt("%.0f", train_median(seeds, "updates")) << " | " << spread_text(c_spread(seeds), "%.1f") << " ("
       << fmt("%.1f–", 100 * pooled->c_ci.lo) << fmt("%.1f", 100 * pooled->c_ci.hi) << ") | " << spread_text(dt_spread(seeds), "%.0f")
       << " | " << vs_p << " | " << vs_u << " |\n";
  }
  md << "\n";
}

/// The mean curve over an approach's seeds: one point per multiple of `every` AV steps that every
/// seed has (the point with the most updates where a seed has two, e.g. its final checkpoint).
std::vector<CurvePoint> mean_curve(const std::vector<const Cell*>& seeds, double every) {
  std::map<long, std::vector<CurvePoint>> at;
  for (const Cell* c : seeds) {
    std::map<long, CurvePoint> mine;
    for (const CurvePoint& p : c->curve) {
      const long k = every > 0 ? std::lround(p.env_steps / every) : static_cast<long>(p.env_steps);
      if (!mine.count(k) || p.updates >= mine[k].updates) mine[k] = p;
    }
    for (const auto& [k, p] : mine) at[k].push_back(p);
  }
  std::vector<CurvePoint> out;
  for (const auto& [k, ps] : at) {
    if (ps.size() != seeds.size()) continue;
    CurvePoint m;
    m.episodes = ps.front().episodes;
    for (const CurvePoint& p : ps) {
      m.env_steps += p.env_steps, m.updates += p.updates, m.c += p.c, m.dt += p.dt;
      m.c_se += p.c_se * p.c_se, m.dt_se += p.dt_se * p.dt_se, m.episodes = std::min(m.episodes, p.episodes);
    }
    const double n = static_cast<double>(ps.size());
    m.env_steps /= n, m.updates /= n, m.c /= n, m.dt /= n;
    m.c_se = std::sqrt(m.c_se) / n, m.dt_se = std::sqrt(m.dt_se) / n;  // the seeds' evaluations are independent
    out.push_back(m);
  }
  return out;
}

double curve_every(const Report& r) {
  const json& b = r.x.plan.value("budget_contents", json::object());
  return b.contains("train") ? b["train"].value("curve_every_env_steps", 0.0) : 0.0;
}

/// How the mean curve ends, from its last step (the last two points):
/// - kFlat: C changes by at most 5 pp and DT by at most 5 %;
/// - kWithinNoise: not flat, but neither change is beyond 1.96 standard errors of the difference
///   of the two points (their episodes' binomial and DT errors, the two points taken as
///   independent: the curve's seeds are the same at every point, so this overstates the noise and
///   leans towards this class);
/// - kChanging: a change beyond both (or the points' episodes are not known), i.e. still learning
///   or unlearning at the end of the budget;
/// - kTooShort: fewer than 3 points.
enum class CurveEnd { kFlat, kWithinNoise, kChanging, kTooShort };

CurveEnd curve_end(const std::vector<CurvePoint>& m) {
  if (m.size() < 3) return CurveEnd::kTooShort;
  const CurvePoint &a = m[m.size() - 2], &z = m.back();
  const double dc = std::fabs(z.c - a.c), ddt = std::fabs(z.dt - a.dt);
  if (dc <= 5.0 && ddt <= 0.05 * std::max(1.0, a.dt)) return CurveEnd::kFlat;
  if (a.episodes < 1 || z.episodes < 1) return CurveEnd::kChanging;
  const double nc = 1.96 * std::hypot(a.c_se, z.c_se), ndt = 1.96 * std::hypot(a.dt_se, z.dt_se);
  return dc <= std::max(5.0, nc) && ddt <= std::max(0.05 * std::max(1.0, a.dt), ndt) ? CurveEnd::kWithinNoise : CurveEnd::kChanging;
}

std::string join(const std::vector<std::string>& v) {
  std::string out;
  for (const std::string& x : v) out += (out.empty() ? "" : "; ") + x;
  return out;
}

/// The curves' ends by class (curve_end), with the last step's change of each one that is not flat.
std::string curve_ends_text(std::map<CurveEnd, std::vector<std::string>>& ends, int curves) {
  std::ostringstream md;
  const auto count = [&](CurveEnd e) { return std::to_string(ends[e].size()); };
  md << "**How the curves end** (the mean curve's last step, between its last two points):\n\n"
     << "- **flat** (C changes by at most 5 pp and DT by at most 5 %): " << count(CurveEnd::kFlat) << " of " << curves << " curves;\n"
     << "- **within the evaluation's noise** (a larger change, but neither beyond 1.96 standard errors of the two points' "
        "difference, from their episodes): "
     << count(CurveEnd::kWithinNoise) << (ends[CurveEnd::kWithinNoise].empty() ? "" : ": " + join(ends[CurveEnd::kWithinNoise])) << ";\n"
     << "- **still changing** (beyond both): " << count(CurveEnd::kChanging)
     << (ends[CurveEnd::kChanging].empty() ? "" : ": " + join(ends[CurveEnd::kChanging])) << ";\n";
  if (!ends[CurveEnd::kTooShort].empty()) md << "- **too short** (under 3 points): " << count(CurveEnd::kTooShort) << ";\n";
  md << "\nThe budget " << (ends[CurveEnd::kChanging].empty() ? "**is** " : "is **not** ")
     << "long enough for the curves by this test: " << count(CurveEnd::kChanging) << " of " << curves << " still change at its end.\n";
  return md.str();
}

/// One H2 comparison per block: VFN+P's seeds against the VFN's (C, %).
struct H2Count {
  int blocks = 0, no_higher = 0, lower_beyond = 0, higher_beyond = 0;
  void add(const Spread& p, const Spread& v) {
    ++blocks;
    no_higher += p.mean <= v.mean;
    lower_beyond += p.hi < v.lo;    // its highest seed below the VFN's lowest
    higher_beyond += p.lo > v.hi;
  }
  /// holds: lower beyond the seeds' spread in more than half the blocks and higher beyond it in none;
  /// against it: higher beyond the spread in more blocks than lower; otherwise not shown.
  std::string verdict() const {
    if (lower_beyond * 2 > blocks && higher_beyond == 0) return "it holds";
    if (higher_beyond > lower_beyond) return "the results are against it";
    return "it is not shown";
  }
  std::string text() const {
    return "VFN+P's mean C is no higher than the VFN's in " + std::to_string(no_higher) + " of " + std::to_string(blocks) +
           " blocks; lower beyond the seeds' spread (its highest seed below the VFN's lowest) in " + std::to_string(lower_beyond) +
           ", higher beyond it (its lowest above the VFN's highest) in " + std::to_string(higher_beyond) + ": **" + verdict() + "**";
  }
};

/// C of the mean curve at `updates` updates, linear between its points (NaN outside them).
double c_at_updates(const std::vector<CurvePoint>& m, double updates) {
  for (size_t i = 1; i < m.size(); ++i) {
    if (updates >= m[i - 1].updates && updates <= m[i].updates) {
      const double w = m[i].updates > m[i - 1].updates ? (updates - m[i - 1].updates) / (m[i].updates - m[i - 1].updates) : 1.0;
      return m[i - 1].c + w * (m[i].c - m[i - 1].c);
    }
  }
  return NAN;
}

}  // namespace

void comparison(Report& r) {
  const json& b = r.x.plan.value("budget_contents", json::object());
  const json t = b.value("train", json::object());
  if (!t.contains("max_env_steps") && r.x.references.empty()) return;  // a budget of seconds: the tables below
  auto& md = r.md;
  md << "## The comparison at equal AV steps, beside the references\n\n"
     << "Every cell trained to the same budget in AV steps (the rate limiter's samples per AV step), with the training seeds "
        "(`fleet.seed`) the budget names; each evaluated greedily with its prioritizer on the held-out seeds above. The "
        "references ran on the same seeds: always-IDLE without a prioritizer and under each prioritizer the approaches use, "
        "and each approach's untrained network under its prioritizer. C and DT: the mean over the training seeds, the seeds' "
        "range in brackets, the 95 % interval of the seeds' episodes pooled in parentheses. **Beats** a reference: a mean C no "
        "higher than the reference's and a mean DT higher.\n\n";
  for (const auto& [s, bh] : blocks(r)) comparison_block(r, s, bh);
}

void greedy_curves(Report& r) {
  const double every = curve_every(r);
  int drawn = 0, curves = 0;
  std::map<CurveEnd, std::vector<std::string>> ends;
  std::ostringstream figs;
  for (const auto& [s, b] : blocks(r)) {
    plot::Panel pc{s + " (" + b + "): greedy C (%)", "AV steps", "C [%]", {}, true};
    plot::Panel pd{s + " (" + b + "): greedy DT (m)", "AV steps", "DT [m]", {}, true};
    pc.x_from_zero = pd.x_from_zero = true;
    int k = 0;
    for (const auto& a : r.approaches) {
      const auto m = mean_curve(r.x.seeds_of(a, s, b), every);
      ++k;
      if (m.size() < 2) continue;
      plot::Series sc{name_of(a), {}, {}, false, k - 1}, sd{name_of(a), {}, {}, false, k - 1};
      for (const CurvePoint& p : m) sc.x.push_back(p.env_steps), sc.y.push_back(p.c), sd.x.push_back(p.env_steps), sd.y.push_back(p.dt);
      pc.series.push_back(sc), pd.series.push_back(sd);
      ++curves;
      const CurvePoint &y = m[m.size() - 2], &z = m.back();
      ends[curve_end(m)].push_back(name_of(a) + " on " + s + " (" + b + fmt(", C %+.0f pp", z.c - y.c) +
                                   fmt(", DT %+.0f %%)", 100 * (z.dt - y.dt) / std::max(1.0, y.dt)));
    }
    if (pc.series.empty()) continue;
    const std::string png = "results_greedy_" + s + "_" + b + ".png";
    plot::write_png(r.img_dir + "/" + png, {pc, pd}, 2, 560, 360);
    figs << "![greedy curves " << s << " " << b << "](" << r.img_rel << "/" << png << ")\n";
    ++drawn;
  }
  if (drawn == 0) return;
  auto& md = r.md;
  md << "## Greedy learning curves\n\nEach cell's kept checkpoints (every " << fmt("%.0f", every)
     << " AV steps) and its untrained network at 0, evaluated greedily with its prioritizer on held-out seeds of their own "
        "(`deploy/curve.sh`: the same seeds for every cell); the mean over the training seeds per approach.\n\n"
     << figs.str() << "\n" << curve_ends_text(ends, curves) << "\n";
}

void verdicts(Report& r) {
  auto& md = r.md;
  md << "## Verdicts, computed from the records\n\nEvery sentence in this section is generated from the records above with "
        "the threshold it states; a re-run rewrites them.\n\n";
  std::map<std::string, int> beats_p, beats_u, present;
  H2Count steps, updates;
  const double every = curve_every(r);
  for (const auto& [s, b] : blocks(r)) {
    std::string best;
    double best_c = INFINITY;
    for (const auto& a : r.approaches) {
      const auto seeds = r.x.seeds_of(a, s, b);
      if (seeds.empty()) continue;
      ++present[a];
      std::string look;
      bool yes = false;
      against(seeds, prioritizer_alone(r, a, s, b, &look), &yes);
      beats_p[a] += yes;
      against(seeds, r.x.reference(s, b, "untrained_" + a), &yes);
      beats_u[a] += yes;
      const double c = c_spread(seeds).mean;
      if (c < best_c) best_c = c, best = name_of(a);
    }
    if (!best.empty()) md << "- " << s << " (" << b << "): the lowest mean C is " << best << "'s, " << fmt("%.1f %%", best_c) << ".\n";
    const auto p = r.x.seeds_of("vfn-p", s, b), v = r.x.seeds_of("vfn", s, b);
    if (p.empty() || v.empty()) continue;
    steps.add(c_spread(p), c_spread(v));
    // at equal updates: each VFN+P seed's last curve point; each VFN seed's curve at VFN+P's median updates
    const auto mp = mean_curve(p, every);
    if (mp.empty()) continue;
    std::vector<double> pc, vc;
    for (const Cell* c : p) {
      const auto m = mean_curve({c}, every);
      if (!m.empty()) pc.push_back(m.back().c);
    }
    for (const Cell* c : v) {
      const double at = c_at_updates(mean_curve({c}, every), mp.back().updates);
      if (std::isfinite(at)) vc.push_back(at);
    }
    if (!pc.empty() && !vc.empty()) updates.add(spread(pc), spread(vc));
  }
  md << "\n**Against the prioritizer alone** (always-IDLE under the approach's own prioritizer; C no higher and DT higher), "
        "and **against the untrained network** under the same prioritizer, in how many of each approach's blocks:";
  for (const auto& a : r.approaches) {
    if (!present.count(a)) continue;
    md << " " << name_of(a) << " " << beats_p[a] << " and " << beats_u[a] << " of " << present[a] << ";";
  }
  md << "\n\n";
  md << "**H2** (VFN+P crashes less than the VFN). The rule: it *holds* where VFN+P's C is lower beyond the training seeds' "
        "spread in more than half the blocks and higher beyond it in none; the results are *against it* where it is higher "
        "beyond the spread in more blocks than lower; otherwise it is *not shown*.\n\n";
  if (steps.blocks > 0) md << "- **At equal AV steps** (the cells' evaluations): " << steps.text() << ".\n";
  if (updates.blocks > 0)
    md << "- **At equal updates** (VFN+P makes fewer updates in the same AV steps: its HPN warm-up's draws count for the rate "
          "limiter): each VFN+P seed's last greedy-curve point against each VFN seed's curve interpolated at VFN+P's mean number "
          "of updates, on the curves' seeds: " << updates.text() << ".\n";
  md << "\n";
  int compared = 0, no_higher = 0;
  for (const Cell& c : r.x.pooled) {
    const double p = c.behaviour == "mixed" ? paper_c(r, c.approach, c.scenario) : NAN;
    if (!std::isfinite(p)) continue;
    ++compared;
    no_higher += c.c() <= p;
  }
  if (compared > 0)
    md << "**Against the paper's Table III**: our C (the seeds pooled) is no higher than the paper's in " << no_higher << " of "
       << compared << " cells; the approaches' order per scenario is the paper's in " << r.order_same << " of " << r.order_total
       << " cells (section above).\n\n";
}

}  // namespace foresight::report
