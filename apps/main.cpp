// jointscan: range scans of an articulated object -> its joint. One executable, subcommands.
#include <cstring>
#include <exception>
#include <iostream>
#include <new>
#include <string>

#include "commands.hpp"
#include "jointscan/core/errors.hpp"

namespace {

struct Command {
  const char* name;
  int (*run)(int, char**);
  const char* summary;
};

constexpr Command kCommands[] = {
    {"estimate", jointscan::apps::run_estimate, "joint parameters from a sequence of relative poses"},
    {"montecarlo", jointscan::apps::run_montecarlo, "the paper's simulation study of the estimators"},
    {"simulate", jointscan::apps::run_simulate, "synthetic range scans of an articulated object with ground truth"},
    {"register", jointscan::apps::run_register, "rigid alignment of two scans (robust ICP, optional global alignment)"},
    {"process", jointscan::apps::run_process, "a folder of range scans -> joint, part meshes, axis overlay"},
    {"export", jointscan::apps::run_export, "robot models (URDF, MJCF) of a process output folder"},
};

void print_usage(std::ostream& os) {
  os << "usage: jointscan COMMAND [options]   (jointscan COMMAND --help for details)\n\n"
        "Range scans of an articulated object -> its joint (type, axis, center, error bars).\n\n"
        "commands:\n";
  for (const auto& c : kCommands) os << "  " << c.name << "\n      " << c.summary << "\n";
  os << "  --version\n      print the version\n";
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    print_usage(std::cerr);
    return 2;
  }
  const std::string name = argv[1];
  if (name == "--help" || name == "-h" || name == "help") {
    print_usage(std::cout);
    return 0;
  }
  if (name == "--version") {
    std::cout << "jointscan " << JOINTSCAN_VERSION << "\n";
    return 0;
  }
  for (const auto& c : kCommands) {
    if (name != c.name) continue;
    try {
      return c.run(argc, argv);
    } catch (const jointscan::UsageError& e) {
      std::cerr << "jointscan " << name << ": " << e.what() << "\n";
      return 2;
    } catch (const jointscan::InputError& e) {
      std::cerr << "jointscan " << name << ": error: " << e.what() << "\n";
      return 2;
    } catch (const jointscan::NoResultError& e) {
      std::cerr << "jointscan " << name << ": no result: " << e.what() << "\n";
      return 1;
    } catch (const std::bad_alloc&) {
      std::cerr << "jointscan " << name << ": out of memory\n";
      return 1;
    } catch (const std::exception& e) {
      std::cerr << "jointscan " << name << ": internal error: " << e.what() << "\n";
      return 1;
    }
  }
  std::cerr << "jointscan: unknown command '" << name << "'\n\n";
  print_usage(std::cerr);
  return 2;
}
