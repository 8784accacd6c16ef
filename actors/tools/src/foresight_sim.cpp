// foresight-sim: replays highway-env scenes and runs the five scenarios with simple policies,
// printing per-episode events and optionally writing a top-down video.
#include "foresight/common/atomic_file.hpp"
#include "foresight/common/cli.hpp"
#include "foresight/common/config.hpp"
#include "foresight/common/npy.hpp"
#include "foresight/common/random.hpp"
#include "foresight/env/env.hpp"
#include "foresight/sim/fixture.hpp"
#include "foresight/sim/render.hpp"
#include "foresight/sim/scenario.hpp"

#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <string>
#include <vector>

using namespace foresight;
using namespace foresight::sim;

namespace {

/// The options of every subcommand (each subcommand reads the ones it registers).
struct Args {
  std::string fixture;
  int steps = 0;
  std::string out;
  std::string scenario;
  std::string config;
  long seed = 0;
  long episodes = 1;
  std::string policy = "idle";
  std::string video;
  long step = 0;
  long agent = 0;
  long time = 0;
  CLI::Option* steps_opt = nullptr;
};

void add_scenario_options(CLI::App& c, Args& a) {
  c.add_option("--scenario", a.scenario, "scenario (" + [] {
    std::string list;
    for (const auto& n : scenario_names()) list += (list.empty() ? "" : "|") + n;
    return list;
  }() + ")")
      ->required()
      ->type_name("NAME")
      ->check(cli::one_of(scenario_names()));
  cli::add_integer(c, "--seed", a.seed, 0, cli::kMaxSeed, "random seed");
  cli::add_config(c, a.config, false, "{\"<scenario>\": {key: value}} overrides of the defaults in actors/README.md");
}

int cmd_replay(const Args& a) {
  Fixture f = load_fixture_file(a.fixture);
  const int steps = a.steps_opt->count() ? a.steps : f.n_steps;
  Road& road = *f.road;
  const bool record = !a.out.empty();
  nlohmann::json out_steps = nlohmann::json::array();
  auto snapshot = [&] {
    nlohmann::json frame = nlohmann::json::array();
    for (const auto& v : road.vehicles()) frame.push_back(vehicle_state_json(road, v));
    out_steps.push_back(std::move(frame));
  };
  if (record) snapshot();
  const auto t0 = std::chrono::steady_clock::now();
  for (int k = 0; k < steps; ++k) {
    road.act();
    road.step(f.dt);
    if (record) snapshot();
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (record) {
    const std::string text = nlohmann::json{{"steps", out_steps}}.dump() + "\n";
    write_file_atomic(a.out, text.data(), text.size());
  } else {
    int crashed = 0;
    for (const auto& v : road.vehicles()) crashed += v.crashed;
    const double vs = static_cast<double>(steps) * road.vehicle_count();
    std::printf("%s: steps=%d vehicles=%d crashed=%d wall=%.6fs vehicle-steps/s=%.0f\n", f.name.c_str(), steps,
                road.vehicle_count(), crashed, wall, wall > 0 ? vs / wall : 0.0);
  }
  return 0;
}

View view_for(const Simulation& sim) {
  View v;
  const auto& road = sim.road();
  if (sim.config().kind == ScenarioKind::kIntersection || sim.config().kind == ScenarioKind::kRoundabout) {
    v.width = v.height = 600;
    v.pixels_per_metre = sim.config().kind == ScenarioKind::kIntersection ? 4.0 : 3.0;
    return v;
  }
  double x = 0;
  int n = 0;
  for (int k = 0; k < sim.av_count(); ++k) {
    const int i = sim.av_index(k);
    if (i >= 0) {
      x += road.vehicles()[i].position.x;
      ++n;
    }
  }
  v.center = {n ? x / n : 0.0, sim.config().kind == ScenarioKind::kMerge ? 6.0 : 4.0};
  v.width = 1000;
  v.height = 200;
  v.pixels_per_metre = 4;
  return v;
}

/// The environment of --scenario with the overrides of --config (every section validated).
env::EnvConfig env_from_args(const Args& a) {
  const ScenarioKind kind = scenario_kind(a.scenario);
  if (a.config.empty()) return env::default_env_config(kind);
  return env::read_env_config(cli::load_config(a.config), a.config, kind);
}

ScenarioConfig scenario_from_args(const Args& a) { return env_from_args(a).scenario; }

int cmd_observe(const Args& a) {
  env::MultiAgentEnv e(env_from_args(a));
  const long seed = a.seed;
  const long steps = a.step;
  e.reset(static_cast<uint64_t>(seed));
  const long agent = a.agent;
  if (agent >= e.agent_count()) {
    throw cli::UsageError("--agent: must be " + cli::integer_range(0, e.agent_count() - 1) + " in " + a.scenario +
                          ", got '" + std::to_string(agent) + "'");
  }
  std::vector<MetaAction> idle(e.agent_count(), MetaAction::kIdle);
  for (long k = 0; k < steps && !e.episode_done(); ++k) e.step(idle.data());
  const auto& oc = e.config().observation;
  const std::string& dir = a.out;
  const int scale = oc.width <= 200 ? 4 : 2;
  const float* vm = e.vm_frame(static_cast<int>(agent), 0);
  const size_t plane = static_cast<size_t>(oc.width) * oc.height;
  const char* names[4] = {"road", "av", "hv", "mission"};
  for (int l = 0; l < oc.channels(); ++l) {
    write_plane_png(dir + "/vm_" + (oc.summed ? "summed" : names[l]) + ".png", vm + l * plane, oc.width, oc.height, scale);
  }
  write_png(dir + "/vm.png", velocity_map_picture(vm, oc.channels(), oc.width, oc.height, scale), oc.width * scale,
            oc.height * scale);
  write_npy(dir + "/vm.npy", vm, {oc.channels(), oc.height, oc.width});
  {
    AtomicOutput out(dir + "/k.csv");
    std::ostream& k = out.stream();
    k << "presence,x,y,v,psi\n";
    const float* km = e.k_frame(static_cast<int>(agent), 0);
    for (int r = 0; r < oc.k_rows(); ++r) {
      for (int c = 0; c < env::ObservationConfig::kColumns; ++c) {
        k << (c ? "," : "") << km[r * env::ObservationConfig::kColumns + c];
      }
      k << "\n";
    }
    out.commit();
  }
  std::printf("agent %ld (vehicle %d) of %s seed %ld at t=%.0fs: %dx%d px, %d channel(s) -> %s\n", agent,
              e.agent(static_cast<int>(agent)).vehicle_id, e.config().scenario.name.c_str(), seed,
              e.simulation().time(), oc.width, oc.height, oc.channels(), dir.c_str());
  return 0;
}

int cmd_snapshot(const Args& a) {
  const ScenarioConfig cfg = scenario_from_args(a);
  const long seed = a.seed;
  const long t = a.time;
  Simulation sim(cfg);
  sim.reset(static_cast<uint64_t>(seed));
  std::vector<MetaAction> idle(sim.av_count(), MetaAction::kIdle);
  while (sim.time() < t - 1e-9 && !sim.done()) sim.step(idle.data());
  const View view = view_for(sim);
  std::vector<unsigned char> frame;
  char line[160];
  std::snprintf(line, sizeof line, "%s  seed %ld  t=%.1fs", cfg.name.c_str(), seed, sim.time());
  render_top_down(sim.road(), view, &frame, {line});
  write_png(a.out, frame, view.width, view.height);
  return 0;
}

/// "vehicle 12 (HV aggressive) at (103.2, 4.0) a-b-1", "vehicle 3 (AV) ...", "obstacle 0".
std::string describe_vehicle(const Simulation& sim, int id) {
  if (id < 0) return "obstacle " + std::to_string(-1 - id);
  const int i = sim.road().index_of_id(id);
  const Vehicle* v = i >= 0 ? &sim.road().vehicles()[i] : nullptr;
  bool av = false;
  for (int k = 0; k < sim.av_count(); ++k) av |= sim.av_id(k) == id;
  std::string role = !v ? "" : av ? " (AV)" : v->is_mission ? " (mission HV)" : std::string(" (HV ") + behaviour_name(v->behaviour) + ")";
  if (v) {
    char at[96];
    std::snprintf(at, sizeof at, " at (%.1f, %.1f) %s-%s-%d", v->position.x, v->position.y,
                  sim.road().network().node_name(v->lane_index.from).c_str(),
                  sim.road().network().node_name(v->lane_index.to).c_str(), v->lane_index.id);
    role += at;
  }
  return "vehicle " + std::to_string(id) + role;
}

/// --video: every simulation frame drawn top-down with, as an inset, what AV 0 sees.
std::unique_ptr<VideoWriter> attach_video(env::MultiAgentEnv& e, const std::string& path, const long& seed, const long& episode) {
  const Simulation& sim = e.simulation();
  const env::EnvConfig& env_cfg = e.config();
  const View v0 = view_for(sim);
  auto video = std::make_unique<VideoWriter>(path, v0.width, v0.height, env_cfg.scenario.simulation_frequency);
  VideoWriter* out = video.get();
  e.set_frame_callback([&sim, &env_cfg, &seed, &episode, out, frame = std::vector<unsigned char>(),
                        vm = std::vector<float>(env_cfg.observation.frame_floats()), visible = std::vector<unsigned char>(),
                        av_list = std::vector<int>()](const Road& road) mutable {
    const auto& oc = env_cfg.observation;
    char line[160];
    std::snprintf(line, sizeof line, "%s  seed %ld  t=%.1fs", env_cfg.scenario.name.c_str(), seed + episode, sim.time());
    const View view = view_for(sim);
    render_top_down(road, view, &frame, {line});
    // inset: what AV 0 sees (its VelocityMap, upscaled)
    av_list.clear();
    for (int k = 0; k < sim.av_count(); ++k) av_list.push_back(sim.av_index(k));
    if (!av_list.empty() && av_list[0] >= 0) {
      env::perceived_vehicles(road, oc, av_list[0], av_list, &visible);
      env::render_velocity_map(road, oc, av_list[0], visible, vm.data());
      const int scale = std::max(1, std::min(view.width / 3 / oc.width, (view.height / 3) / oc.height));
      const auto inset = velocity_map_picture(vm.data(), oc.channels(), oc.width, oc.height, scale);
      paste(&frame, view.width, view.height, inset, oc.width * scale, oc.height * scale, view.width - oc.width * scale - 4,
            view.height - oc.height * scale - 4);
    }
    out->write(frame);
  });
  return video;
}

int cmd_run(const Args& a) {
  env::EnvConfig env_cfg = env_from_args(a);
  const std::string& policy = a.policy;
  if (policy == "idm") env_cfg.scenario.av_driver = "idm";
  const ScenarioConfig& cfg = env_cfg.scenario;
  const long seed = a.seed;
  const long episodes = a.episodes;
  env::MultiAgentEnv e(env_cfg);
  const Simulation& sim = e.simulation();
  long episode = 0;
  std::unique_ptr<VideoWriter> video = a.video.empty() ? nullptr : attach_video(e, a.video, seed, episode);
  RandomStream policy_rng(static_cast<uint64_t>(seed), 7);
  env::MetricsAggregator totals;
  for (episode = 0; episode < episodes; ++episode) {
    e.reset(static_cast<uint64_t>(seed + episode));
    std::printf("episode %ld scenario=%s seed=%ld avs=%d vehicles=%d\n", episode, cfg.name.c_str(), seed + episode,
                sim.av_count(), sim.road().vehicle_count());
    std::vector<MetaAction> actions(sim.av_count(), MetaAction::kIdle);
    int lane_changes = 0, crashes = 0;
    bool success = false;
    while (!e.episode_done()) {
      if (policy == "random") {
        for (auto& act : actions) act = static_cast<MetaAction>(policy_rng.integer(kActionCount));
      }
      e.step(actions.data());
      const auto& ev = e.events();
      auto who = [&sim](int id) { return describe_vehicle(sim, id); };
      for (const auto& c : ev.frames.crashes) {
        ++crashes;
        std::printf("  t=%4.1fs crash: %s with %s\n", sim.time(), who(c.a).c_str(), who(c.b).c_str());
      }
      lane_changes += static_cast<int>(ev.frames.lane_changes.size());
      if (ev.mission_success) {
        success = true;
        std::printf("  t=%4.1fs mission vehicle %d reached its goal\n", sim.time(), sim.mission_id());
      }
      for (int id : ev.offroad) std::printf("  t=%4.1fs vehicle %d off-road\n", sim.time(), id);
    }
    const env::EpisodeMetrics m = e.metrics();
    totals.add(m);
    std::printf("  end t=%.1fs crashes=%d crashed_any=%s av_crash=%s hv_only_crash=%s lane_changes=%d "
                "mean_av_distance=%.1fm",
                sim.time(), crashes, m.crashed ? "yes" : "no", m.av_crash ? "yes" : "no", m.hv_only_crash ? "yes" : "no",
                lane_changes, m.dt_av);
    if (sim.mission_id() >= 0) std::printf(" mission=%s", success ? "success" : "not reached");
    std::printf("\n");
  }
  if (video) {
    video->finish();
    std::printf("video: %s (%d frames)\n", a.video.c_str(), video->frames());
  }
  for (const auto& r : totals.rows()) {
    std::printf("summary scenario=%s behaviour=%s policy=%s episodes=%d C=%.2f%% av_crash=%.2f%% hv_only_crash=%.2f%%\n",
                r.scenario.c_str(), r.behaviour.c_str(), policy.c_str(), r.episodes, r.crash_percent(),
                r.av_crash_percent(), r.hv_only_crash_percent());
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Replays highway-env scenes and runs the five scenarios with simple policies.", "foresight-sim"};
  app.require_subcommand(1);
  Args a;

  auto* replay = app.add_subcommand("replay", "replay a highway-env reference scene");
  replay->footer(
      "Runs a scene in the shared/reference/highway_env format for K steps and writes\n"
      "{\"steps\": [[{x, y, speed, heading, lane, target_lane, crashed}, ...], ...]} with steps[0] the\n"
      "initial state. Without --out, prints a one-line summary.");
  replay->add_option("fixture", a.fixture, "scene file")->required()->type_name("FIXTURE.json");
  a.steps_opt = cli::add_integer_opt(*replay, "--steps", a.steps, 0, kMaxFixtureSteps, "steps to run, default: the file's n_steps");
  replay->add_option("--out", a.out, "where to write the states")->type_name("OUT.json");

  auto* run = app.add_subcommand("run", "run episodes of a scenario with a simple policy");
  run->footer("Runs E episodes of a scenario from seed S (episode e uses seed S+e) and prints each\n"
              "episode's events. An episode ends when every AV is done (crashed, arrived) or at the\n"
              "scenario's duration, as in training. The last line sums up all episodes:\n"
              "  summary scenario=.. behaviour=.. policy=.. episodes=N C=..% av_crash=..% hv_only_crash=..%\n"
              "C: episodes with any crash; av_crash: with a crash involving an AV; hv_only_crash: with a\n"
              "crash between two HVs or an HV and an obstacle.");
  add_scenario_options(*run, a);
  cli::add_integer(*run, "--episodes", a.episodes, 1, 1000000, "episodes to run");
  cli::add_choice(*run, "--policy", a.policy, {"idle", "random", "idm"},
                  "AV policy: idle (always IDLE), random (uniform meta-actions), idm (every AV replaced by an "
                  "IDM/MOBIL driver of the conservative preset, a careful reference; the scenario key "
                  "av_driver \"idm\")");
  run->add_option("--video", a.video, "top-down video of every episode")->type_name("FILE.avi|FILE.mp4");

  auto* observe = app.add_subcommand("observe", "write what one AV observes");
  observe->footer(
      "Runs K policy steps with idle AVs and writes what AV A sees: one PNG per VelocityMap layer\n"
      "(vm_road.png, vm_av.png, vm_hv.png, vm_mission.png, or vm_summed.png), a colour composite vm.png,\n"
      "the raw floats vm.npy ([C][H][W] float32, NumPy format) and K as k.csv. The config may also hold\n"
      "\"observation\" and \"reward\" sections.");
  add_scenario_options(*observe, a);
  cli::add_integer(*observe, "--step", a.step, 0, 10000, "policy steps before the observation");
  cli::add_integer(*observe, "--agent", a.agent, 0, 1000, "AV index (below the scenario's AV count)");
  observe->add_option("--out", a.out, "output folder")->required()->type_name("DIR");

  auto* snapshot = app.add_subcommand("snapshot", "write a top-down picture");
  snapshot->footer("Runs one episode with idle AVs for T seconds and writes a top-down picture.");
  add_scenario_options(*snapshot, a);
  cli::add_integer(*snapshot, "--time", a.time, 0, 600, "seconds to run [s]");
  snapshot->add_option("--out", a.out, "picture")->required()->type_name("FILE.png");

  return cli::run_cli("foresight-sim", app, argc, argv, [&] {
    if (replay->parsed()) return cmd_replay(a);
    if (run->parsed()) return cmd_run(a);
    if (observe->parsed()) return cmd_observe(a);
    return cmd_snapshot(a);
  });
}
