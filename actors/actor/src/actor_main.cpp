// foresight-actor: runs several multi-agent environments, acts epsilon-greedily with the latest
// weights it received (the AV slot in training with w+, the others with w-), and publishes
// transitions in batches, episode summaries and its status over DDS. Starts before or after the
// learner; while no learner is matched it holds a bounded queue of batches and says so. This file
// reads the options; the application is ActorApp (actor_app.hpp).
#include "actor_app.hpp"

#include "foresight/common/cli.hpp"
#include "foresight/common/process.hpp"
#include "foresight/fleet/fleet_config.hpp"

using namespace foresight;

int main(int argc, char** argv) {
  CLI::App app{"Runs the environments of the fleet config's \"actor\" section and publishes transitions to the "
               "learner over DDS (domain $FORESIGHT_DOMAIN, QoS $FORESIGHT_QOS); stops on Ctrl-C/SIGTERM, after "
               "--duration seconds or --max-steps policy steps per env.", "foresight-actor"};
  std::string config_path;
  actor::ActorOptions o;
  cli::add_config(app, config_path, true, "fleet config (JSON)");
  cli::add_integer(app, "--actor-id", o.actor_id, 0, 4095, "this actor's id");
  cli::add_integer(app, "--seed", o.seed, -1, cli::kMaxSeed, "first episode seed; -1: 1000003 x actor id + 1000000007 x fleet.seed");
  cli::add_number(app, "--duration", o.duration_s, 0, 1e9, "seconds to run");
  cli::add_integer(app, "--max-steps", o.max_steps, -1, 1000000000000LL, "policy steps per env; -1: no limit");
  app.add_option("--stats", o.stats_path, "writes what was sent (batches, steps, episodes) as JSON at exit")->type_name("OUT.json");
  return cli::run_cli("foresight-actor", app, argc, argv, [&] {
    const fleet::FleetConfig fc = fleet::read_fleet_config(config_path);
    install_stop_handlers();
    actor::ActorApp actor(fc, o);
    return actor.run();
  });
}
