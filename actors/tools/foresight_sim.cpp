// foresight-sim: replays highway-env scenes and runs the five scenarios with simple policies,
// printing per-episode events and optionally writing a top-down video.
#include "foresight/common/atomic_file.hpp"
#include "foresight/common/config.hpp"
#include "foresight/common/npy.hpp"
#include "foresight/common/process.hpp"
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

const char* kUsage = R"(usage:
  foresight-sim replay FIXTURE.json [--steps K] [--out OUT.json]
      Runs a scene in the shared/reference/highway_env format for K steps (default: the file's
      n_steps) and writes {"steps": [[{x, y, speed, heading, lane, target_lane, crashed}, ...], ...]}
      with steps[0] the initial state. Without --out, prints a one-line summary.
  foresight-sim run --scenario NAME [--seed S] [--episodes E] [--policy idle|random]
                    [--config FILE.json] [--video FILE.avi|FILE.mp4]
      Runs E episodes (default 1) of highway|merge|exit|intersection|roundabout from seed S
      (default 0; episode e uses seed S+e) and prints each episode's events. FILE.json holds
      {"<scenario>": {key: value, ...}} overrides of the defaults in actors/README.md.
  foresight-sim observe --scenario NAME [--seed S] [--step K] [--agent A] [--config FILE.json] --out DIR
      Runs K policy steps (default 0) with idle AVs and writes what AV A (default 0) sees: one PNG
      per VelocityMap layer (vm_road.png, vm_av.png, vm_hv.png, vm_mission.png, or vm_summed.png),
      a colour composite vm.png, the raw floats vm.npy ([C][H][W] float32, NumPy format) and K as
      k.csv. FILE.json may also hold "observation" and "reward" sections.
  foresight-sim snapshot --scenario NAME [--seed S] [--time T] [--config FILE.json] --out FILE.png
      Runs one episode with idle AVs for T seconds (default 0) and writes a top-down picture.
)";

int cmd_replay(int argc, char** argv) {
  const Options a(argc, argv, {"--steps", "--out"}, 2);
  a.expect_positional(1, "exactly one FIXTURE.json");
  Fixture f = load_fixture_file(a.positional()[0]);
  const int steps = static_cast<int>(a.integer("--steps", f.n_steps, 0, 10000000));
  Road& road = *f.road;
  const bool record = a.has("--out") > 0;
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
    write_file_atomic(a.get("--out"), text.data(), text.size());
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
env::EnvConfig env_from_args(const Options& a) {
  if (!a.has("--scenario")) throw std::invalid_argument("needs --scenario NAME");
  const ScenarioKind kind = scenario_kind(a.get("--scenario"));
  if (!a.has("--config")) return env::default_env_config(kind);
  const std::string path = a.get("--config");
  return env::read_env_config(load_json_file(path), path, kind);
}

ScenarioConfig scenario_from_args(const Options& a) { return env_from_args(a).scenario; }

int cmd_observe(int argc, char** argv) {
  const Options a(argc, argv, {"--scenario", "--seed", "--step", "--agent", "--config", "--out"}, 2);
  a.expect_positional(0, "");
  if (!a.has("--out")) throw std::invalid_argument("observe needs --out DIR");
  env::MultiAgentEnv e(env_from_args(a));
  const long seed = a.integer("--seed", 0, 0, 1L << 40);
  const long steps = a.integer("--step", 0, 0, 10000);
  e.reset(static_cast<uint64_t>(seed));
  const long agent = a.integer("--agent", 0, 0, e.agent_count() - 1);
  std::vector<MetaAction> idle(e.agent_count(), MetaAction::kIdle);
  for (long k = 0; k < steps && !e.episode_done(); ++k) e.step(idle.data());
  const auto& oc = e.config().observation;
  const std::string dir = a.get("--out");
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
    std::ofstream k(dir + "/k.csv");
    if (!k) throw std::runtime_error("cannot write '" + dir + "/k.csv'");
    k << "presence,x,y,v,psi\n";
    const float* km = e.k_frame(static_cast<int>(agent), 0);
    for (int r = 0; r < oc.k_rows(); ++r) {
      for (int c = 0; c < env::ObservationConfig::kColumns; ++c) {
        k << (c ? "," : "") << km[r * env::ObservationConfig::kColumns + c];
      }
      k << "\n";
    }
    if (!k) throw std::runtime_error("failed writing '" + dir + "/k.csv'");
  }
  std::printf("agent %ld (vehicle %d) of %s seed %ld at t=%.0fs: %dx%d px, %d channel(s) -> %s\n", agent,
              e.agent(static_cast<int>(agent)).vehicle_id, e.config().scenario.name.c_str(), seed,
              e.simulation().time(), oc.width, oc.height, oc.channels(), dir.c_str());
  return 0;
}

int cmd_snapshot(int argc, char** argv) {
  const Options a(argc, argv, {"--scenario", "--seed", "--time", "--config", "--out"}, 2);
  a.expect_positional(0, "");
  if (!a.has("--out")) throw std::invalid_argument("snapshot needs --out FILE.png");
  const ScenarioConfig cfg = scenario_from_args(a);
  const long seed = a.integer("--seed", 0, 0, 1L << 40);
  const long t = a.integer("--time", 0, 0, 600);
  Simulation sim(cfg);
  sim.reset(static_cast<uint64_t>(seed));
  std::vector<MetaAction> idle(sim.av_count(), MetaAction::kIdle);
  while (sim.time() < t - 1e-9 && !sim.done()) sim.step(idle.data());
  const View view = view_for(sim);
  std::vector<unsigned char> frame;
  char line[160];
  std::snprintf(line, sizeof line, "%s  seed %ld  t=%.1fs", cfg.name.c_str(), seed, sim.time());
  render_top_down(sim.road(), view, &frame, {line});
  write_png(a.get("--out"), frame, view.width, view.height);
  return 0;
}

int cmd_run(int argc, char** argv) {
  const Options a(argc, argv, {"--scenario", "--seed", "--episodes", "--policy", "--video", "--config"}, 2);
  a.expect_positional(0, "");
  const env::EnvConfig env_cfg = env_from_args(a);
  const ScenarioConfig& cfg = env_cfg.scenario;
  const auto& oc = env_cfg.observation;
  std::vector<float> vm(oc.frame_floats());
  std::vector<unsigned char> visible;
  std::vector<int> av_list;
  const long seed = a.integer("--seed", 0, 0, 1L << 40);
  const long episodes = a.integer("--episodes", 1, 1, 1000000);
  const std::string policy = a.get("--policy", "idle");
  if (policy != "idle" && policy != "random") throw std::invalid_argument("--policy must be idle or random");
  Simulation sim(cfg);
  std::unique_ptr<VideoWriter> video;
  std::vector<unsigned char> frame;
  long episode = 0;
  if (a.has("--video")) {
    const View v0 = view_for(sim);
    video = std::make_unique<VideoWriter>(a.get("--video"), v0.width, v0.height, cfg.simulation_frequency);
    sim.set_frame_callback([&](const Road& road) {
      char line[160];
      std::snprintf(line, sizeof line, "%s  seed %ld  t=%.1fs", cfg.name.c_str(), seed + episode, sim.time());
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
        paste(&frame, view.width, view.height, inset, oc.width * scale, oc.height * scale,
              view.width - oc.width * scale - 4, view.height - oc.height * scale - 4);
      }
      video->write(frame);
    });
  }
  RandomStream policy_rng(static_cast<uint64_t>(seed), 7);
  for (episode = 0; episode < episodes; ++episode) {
    sim.reset(static_cast<uint64_t>(seed + episode));
    std::printf("episode %ld scenario=%s seed=%ld avs=%d vehicles=%d\n", episode, cfg.name.c_str(), seed + episode,
                sim.av_count(), sim.road().vehicle_count());
    std::vector<MetaAction> actions(sim.av_count(), MetaAction::kIdle);
    int lane_changes = 0, crashes = 0;
    bool success = false;
    while (!sim.done()) {
      if (policy == "random") {
        for (auto& act : actions) act = static_cast<MetaAction>(policy_rng.integer(kActionCount));
      }
      const auto& ev = sim.step(actions.data());
      auto who = [&](int id) {
        if (id < 0) return "obstacle " + std::to_string(-1 - id);
        const int i = sim.road().index_of_id(id);
        const Vehicle* v = i >= 0 ? &sim.road().vehicles()[i] : nullptr;
        std::string role = !v ? "" : v->kind == VehicleKind::kControlled ? " (AV)" : v->is_mission ? " (mission HV)"
                                                                      : std::string(" (HV ") + behaviour_name(v->behaviour) + ")";
        return "vehicle " + std::to_string(id) + role;
      };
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
    double av_distance = 0;
    int avs = 0;
    for (int k = 0; k < sim.av_count(); ++k) {
      const int i = sim.av_index(k);
      if (i >= 0) {
        av_distance += sim.road().vehicles()[i].distance_travelled;
        ++avs;
      }
    }
    std::printf("  end t=%.1fs crashes=%d crashed_any=%s lane_changes=%d mean_av_distance=%.1fm", sim.time(), crashes,
                sim.any_crash() ? "yes" : "no", lane_changes, avs ? av_distance / avs : 0.0);
    if (sim.mission_id() >= 0) std::printf(" mission=%s", success ? "success" : "not reached");
    std::printf("\n");
  }
  if (video) std::printf("video: %s (%d frames)\n", a.get("--video").c_str(), video->frames());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h") {
    std::fputs(kUsage, argc < 2 ? stderr : stdout);
    return argc < 2 ? 2 : 0;
  }
  const std::string cmd = argv[1];
  try {
    if (cmd == "replay") return cmd_replay(argc, argv);
    if (cmd == "run") return cmd_run(argc, argv);
    if (cmd == "snapshot") return cmd_snapshot(argc, argv);
    if (cmd == "observe") return cmd_observe(argc, argv);
    std::fprintf(stderr, "foresight-sim: unknown command '%s'\n%s", cmd.c_str(), kUsage);
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "foresight-sim: error: %s\n", e.what());
    return 1;
  }
}
