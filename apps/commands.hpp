#pragma once
// The subcommands of the one `jointscan` executable. Each takes the whole argv (argv[1] is
// the command name) and returns the exit code of docs/cli.md; errors are thrown as the types of
// jointscan/errors.hpp and turned into messages and exit codes by main().

namespace jointscan::apps {

int run_estimate(int argc, char** argv);
int run_montecarlo(int argc, char** argv);
int run_simulate(int argc, char** argv);
int run_process(int argc, char** argv);
int run_register(int argc, char** argv);
int run_export(int argc, char** argv);

}  // namespace jointscan::apps
