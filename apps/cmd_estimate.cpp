// Placeholder while the foundation issue is in progress; replaced by the real command.
#include "commands.hpp"
#include "jointscan/errors.hpp"
namespace jointscan::apps {
int run_estimate(int, char**) { throw NoResultError("estimate: not built yet"); }
}  // namespace jointscan::apps
