// The subcommands of foresight-predict that live in their own files (argv[1] is the subcommand;
// each parses from argv[2], throws std::invalid_argument for bad arguments and returns the exit
// code).
#pragma once

namespace foresight::predictor {

int train_kinematic_main(int argc, char** argv);  ///< cmd_train_kinematic.cpp
int chain_strip_main(int argc, char** argv);      ///< cmd_chain_strip.cpp
int eval_main(int argc, char** argv);             ///< cmd_eval.cpp
int fit_gp_main(int argc, char** argv);           ///< cmd_fit_gp.cpp

}  // namespace foresight::predictor
