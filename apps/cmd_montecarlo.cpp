// Placeholder while the foundation issue is in progress; replaced by the real command.
#include "commands.hpp"
#include "jointscan/errors.hpp"
namespace jointscan::apps {
int run_montecarlo(int, char**) { throw NoResultError("montecarlo: not built yet"); }
}  // namespace jointscan::apps
