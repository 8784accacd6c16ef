#include "foresight/predictor/predictor_config.hpp"

namespace foresight::predictor {

namespace {

GpHyperparameters read_hyperparameters(ConfigSection s, const GpHyperparameters& def) {
  GpHyperparameters h;
  h.linear_variance = s.number("linear_variance", def.linear_variance, 1e-12, 1e12);
  h.signal_variance = s.number("signal_variance", def.signal_variance, 1e-12, 1e12);
  h.length_scale = s.number("length_scale", def.length_scale, 1e-12, 1e12);
  h.noise_variance = s.number("noise_variance", def.noise_variance, 1e-12, 1e12);
  s.finish();
  return h;
}

nlohmann::json to_json(const GpHyperparameters& h) {
  return {{"linear_variance", h.linear_variance},
          {"signal_variance", h.signal_variance},
          {"length_scale", h.length_scale},
          {"noise_variance", h.noise_variance}};
}

}  // namespace

PredictorOptions read_predictor_options(ConfigSection section) {
  PredictorOptions o;
  {
    ConfigSection gp = section.section("gp");
    const std::string norm = gp.choice("normalization", "mean-std", {"none", "mean", "mean-std"});
    o.gp.normalization = norm == "none" ? Normalization::kNone
                         : norm == "mean" ? Normalization::kMean
                                          : Normalization::kMeanStd;
    const std::string origin = gp.choice("time_origin", "first", {"first", "mean", "absolute"});
    o.gp.time_origin = origin == "first" ? TimeOrigin::kFirst
                       : origin == "mean" ? TimeOrigin::kMean
                                          : TimeOrigin::kAbsolute;
    o.gp.alpha = gp.number("alpha", o.gp.alpha, 0.0, 1.0);
    o.gp.jitter_initial = gp.number("jitter_initial", o.gp.jitter_initial, 1e-16, 1.0);
    o.gp.jitter_max = gp.number("jitter_max", o.gp.jitter_max, o.gp.jitter_initial, 1.0);
    gp.finish();
  }
  {
    ConfigSection fit = section.section("fit");
    o.fit.restarts = fit.integer("restarts", o.fit.restarts, 0, 100);
    o.fit.seed = static_cast<uint64_t>(fit.integer("seed", static_cast<int>(o.fit.seed), 0, 2147483647));
    o.fit.initial = read_hyperparameters(fit.section("initial"), o.fit.initial);
    o.fit.bounds.lower = read_hyperparameters(fit.section("lower"), o.fit.bounds.lower);
    o.fit.bounds.upper = read_hyperparameters(fit.section("upper"), o.fit.bounds.upper);
    o.fit.lbfgs.memory = fit.integer("memory", o.fit.lbfgs.memory, 1, 100);
    o.fit.lbfgs.max_iterations = fit.integer("max_iterations", o.fit.lbfgs.max_iterations, 1, 100000);
    o.fit.lbfgs.gradient_tolerance = fit.number("gradient_tolerance", o.fit.lbfgs.gradient_tolerance, 0.0, 1.0);
    o.fit.lbfgs.function_tolerance = fit.number("function_tolerance", o.fit.lbfgs.function_tolerance, 0.0, 1.0);
    fit.finish();
    const LogParameters lo = o.fit.bounds.lower.to_log(), hi = o.fit.bounds.upper.to_log();
    for (int i = 0; i < GpHyperparameters::kCount; ++i) {
      if (lo[i] > hi[i]) throw ConfigError(section.file() + ": " + section.key_path("fit.lower") +
                                           " exceeds fit.upper for some hyperparameter");
    }
  }
  o.history = section.integer("history", o.history, 0, 100000);
  if (section.has("fixed")) {
    ConfigSection fixed = section.section("fixed");
    const GpHyperparameters def;
    if (fixed.has("speed")) o.speed = read_hyperparameters(fixed.section("speed"), def);
    if (fixed.has("heading")) o.heading = read_hyperparameters(fixed.section("heading"), def);
    if (fixed.has("x")) o.x = read_hyperparameters(fixed.section("x"), def);
    if (fixed.has("y")) o.y = read_hyperparameters(fixed.section("y"), def);
    fixed.finish();
  }
  section.finish();
  return o;
}

nlohmann::json to_json(const PredictorOptions& o) {
  const char* norm = o.gp.normalization == Normalization::kNone   ? "none"
                     : o.gp.normalization == Normalization::kMean ? "mean"
                                                                  : "mean-std";
  const char* origin = o.gp.time_origin == TimeOrigin::kFirst  ? "first"
                       : o.gp.time_origin == TimeOrigin::kMean ? "mean"
                                                               : "absolute";
  nlohmann::json j;
  j["gp"] = {{"normalization", norm},
             {"time_origin", origin},
             {"alpha", o.gp.alpha},
             {"jitter_initial", o.gp.jitter_initial},
             {"jitter_max", o.gp.jitter_max}};
  j["fit"] = {{"restarts", o.fit.restarts},
              {"seed", o.fit.seed},
              {"initial", to_json(o.fit.initial)},
              {"lower", to_json(o.fit.bounds.lower)},
              {"upper", to_json(o.fit.bounds.upper)},
              {"memory", o.fit.lbfgs.memory},
              {"max_iterations", o.fit.lbfgs.max_iterations},
              {"gradient_tolerance", o.fit.lbfgs.gradient_tolerance},
              {"function_tolerance", o.fit.lbfgs.function_tolerance}};
  j["history"] = o.history;
  nlohmann::json fixed = nlohmann::json::object();
  if (o.speed) fixed["speed"] = to_json(*o.speed);
  if (o.heading) fixed["heading"] = to_json(*o.heading);
  if (o.x) fixed["x"] = to_json(*o.x);
  if (o.y) fixed["y"] = to_json(*o.y);
  if (!fixed.empty()) j["fixed"] = fixed;
  return j;
}

}  // namespace foresight::predictor
