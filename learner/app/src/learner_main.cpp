// foresight-learner: ingests transitions from every actor into a replay buffer that stores each
// frame once, trains the Q-network with double DQN, publishes weights and the semi-sequential
// schedule (paper Algorithm 4), writes checkpoints atomically and resumes from the latest one on
// restart. This file reads the options; the application is LearnerApp (learner_app.hpp), its
// loop TrainingLoop (training_loop.hpp).
#include "learner_app.hpp"
#include "learner_status.hpp"
#include "trainee.hpp"

#include "foresight/common/cli.hpp"
#include "foresight/common/process.hpp"
#include "foresight/fleet/approach.hpp"
#include "foresight/fleet/fleet_config.hpp"

#include <cstdio>

using namespace foresight;

int main(int argc, char** argv) {
  CLI::App app{"Trains the VFN from the transitions of every actor on DDS domain $FORESIGHT_DOMAIN and publishes "
               "weights and the schedule; resumes from the newest valid checkpoint; stops on Ctrl-C/SIGTERM, after "
               "--duration seconds, --max-updates updates, --max-episodes episodes or fleet.max_env_steps AV steps, "
               "writing a final checkpoint.", "foresight-learner"};
  std::string config_path, checkpoint_dir;
  learner_app::LearnerOptions o;
  bool check_only = false, list_approaches = false;
  CLI::Option* config = cli::add_config(app, config_path, false, "fleet config (JSON)");
  cli::add_number(app, "--duration", o.duration_s, 0, 1e9, "seconds of training");
  cli::add_integer(app, "--max-updates", o.max_updates, -1, 1000000000000LL, "stop after this many updates; -1: no limit");
  cli::add_integer(app, "--max-episodes", o.max_episodes, -1, 1000000000LL,
                   "stop once this many episodes were received, counting those of the resumed checkpoint; "
                   "-1: the config's fleet.max_episodes (0 there: no limit)");
  app.add_option("--checkpoint-dir", checkpoint_dir, "overrides learner.checkpoint_dir")->type_name("DIR");
  app.add_option("--stats", o.stats_path, "writes what was received per actor and rejected, as JSON at exit")->type_name("OUT.json");
  app.add_option("--episodes-log", o.episodes_path, "appends one CSV line per episode (the learning curve)")->type_name("OUT.csv");
  app.add_flag("--check-config", check_only, "validate the whole config file, print the launcher's values as JSON, exit");
  app.add_flag("--list-approaches", list_approaches,
               "print the approach table (names, networks, algorithms, prioritizers), the scenarios and the behaviours as JSON, exit");
  return cli::run_cli("foresight-learner", app, argc, argv, [&] {
    if (list_approaches) return std::printf("%s\n", fleet::approach_table().dump(1).c_str()) > 0 ? 0 : 1;
    if (!config->count()) throw cli::UsageError("--config is required (unless --list-approaches)");
    fleet::FleetConfig fc = fleet::read_fleet_config(config_path);
    learner_app::check_memory(fc, config_path);
    if (check_only) return learner_app::print_launch_values(fc);
    if (!checkpoint_dir.empty()) fc.learner.checkpoint_dir = checkpoint_dir;
    if (o.max_episodes < 0) o.max_episodes = fc.fleet.max_episodes > 0 ? fc.fleet.max_episodes : -1;
    install_stop_handlers();
    learner_app::LearnerApp learner(fc, o);
    return learner.run();
  });
}
