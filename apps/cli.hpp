#pragma once
// A small command-line parser shared by every subcommand: options with help text, typed
// values, `--help`, and a UsageError (exit 2) for anything unknown or malformed.
#include <functional>
#include <string>
#include <vector>

namespace jointscan::cli {

class ArgParser {
 public:
  // `usage` is the synopsis after "jointscan", e.g. "estimate [options] POSES_FILE".
  ArgParser(std::string usage, std::string description);

  // A boolean switch: present -> true.
  void flag(const std::string& name, const std::string& help, bool* out);
  // An option taking one value, e.g. `--trials N`. `metavar` names the value in the help.
  void option(const std::string& name, const std::string& metavar, const std::string& help,
              std::string* out);
  void option(const std::string& name, const std::string& metavar, const std::string& help,
              int* out);
  void option(const std::string& name, const std::string& metavar, const std::string& help,
              double* out);
  // Comma-separated numbers, e.g. `--ranges 45,90,180`.
  void option(const std::string& name, const std::string& metavar, const std::string& help,
              std::vector<double>* out);
  void option(const std::string& name, const std::string& metavar, const std::string& help,
              std::vector<int>* out);
  // A required positional argument, in order of declaration.
  void positional(const std::string& name, const std::string& help, std::string* out);
  // Free text printed after the option list in --help (protocol notes, examples).
  void epilog(const std::string& text);

  // Parses argv[first..argc). Returns false when --help was printed (exit 0).
  // Throws UsageError for unknown options, missing values and bad numbers.
  bool parse(int argc, char** argv, int first = 2);
  std::string help() const;

 private:
  struct Option {
    std::string name, metavar, help;
    bool takes_value;
    std::function<void(const std::string&)> set;
  };
  struct Positional {
    std::string name, help;
    std::string* out;
  };
  std::string usage_, description_, epilog_;
  std::vector<Option> options_;
  std::vector<Positional> positionals_;
};

// Parses a whole number or a real number, or throws UsageError naming `what`.
int parse_int(const std::string& text, const std::string& what);
double parse_double(const std::string& text, const std::string& what);

}  // namespace jointscan::cli
