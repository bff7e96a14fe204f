#include "cli.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <sstream>
#include <utility>

#include "jointscan/core/errors.hpp"

namespace jointscan::cli {

int parse_int(const std::string& text, const std::string& what) {
  errno = 0;
  char* end = nullptr;
  const long v = std::strtol(text.c_str(), &end, 10);
  if (text.empty() || *end != '\0' || errno == ERANGE || v < -2147483647L || v > 2147483647L)
    throw UsageError(what + ": '" + text + "' is not a whole number");
  return static_cast<int>(v);
}

double parse_double(const std::string& text, const std::string& what) {
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || *end != '\0' || errno == ERANGE || !std::isfinite(v))
    throw UsageError(what + ": '" + text + "' is not a finite number");
  return v;
}

template <typename T, typename Parse>
static std::vector<T> parse_list(const std::string& text, const std::string& what, Parse parse) {
  std::vector<T> values;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) values.push_back(parse(item, what));
  if (values.empty()) throw UsageError(what + ": empty list");
  return values;
}

ArgParser::ArgParser(std::string usage, std::string description)
    : usage_(std::move(usage)), description_(std::move(description)) {}

void ArgParser::flag(const std::string& name, const std::string& help, bool* out) {
  options_.push_back({name, "", help, false, [out](const std::string&) { *out = true; }});
}

void ArgParser::option(const std::string& name, const std::string& metavar,
                       const std::string& help, std::string* out) {
  options_.push_back({name, metavar, help, true, [out](const std::string& v) { *out = v; }});
}

void ArgParser::option(const std::string& name, const std::string& metavar,
                       const std::string& help, int* out) {
  options_.push_back(
      {name, metavar, help, true, [out, name](const std::string& v) { *out = parse_int(v, name); }});
}

void ArgParser::option(const std::string& name, const std::string& metavar,
                       const std::string& help, double* out) {
  options_.push_back({name, metavar, help, true,
                      [out, name](const std::string& v) { *out = parse_double(v, name); }});
}

void ArgParser::option(const std::string& name, const std::string& metavar,
                       const std::string& help, std::vector<double>* out) {
  options_.push_back({name, metavar, help, true, [out, name](const std::string& v) {
                        *out = parse_list<double>(v, name, parse_double);
                      }});
}

void ArgParser::option(const std::string& name, const std::string& metavar,
                       const std::string& help, std::vector<int>* out) {
  options_.push_back({name, metavar, help, true, [out, name](const std::string& v) {
                        *out = parse_list<int>(v, name, parse_int);
                      }});
}

void ArgParser::positional(const std::string& name, const std::string& help, std::string* out) {
  positionals_.push_back({name, help, out});
}

void ArgParser::epilog(const std::string& text) { epilog_ = text; }

bool ArgParser::parse(int argc, char** argv, int first) {
  std::size_t next_positional = 0;
  for (int i = first; i < argc; ++i) {
    std::string arg = argv[i];
    if (arg == "--help" || arg == "-h") {
      std::cout << help();
      return false;
    }
    if (arg.size() > 1 && arg[0] == '-' && !(std::isdigit(static_cast<unsigned char>(arg[1])))) {
      std::string value;
      bool has_inline_value = false;
      if (const auto eq = arg.find('='); eq != std::string::npos) {
        value = arg.substr(eq + 1);
        arg = arg.substr(0, eq);
        has_inline_value = true;
      }
      const Option* match = nullptr;
      for (const auto& o : options_)
        if (o.name == arg) match = &o;
      if (!match) throw UsageError("unknown option '" + arg + "' (see --help)");
      if (match->takes_value && !has_inline_value) {
        if (i + 1 >= argc) throw UsageError("option " + arg + " needs a value " + match->metavar);
        value = argv[++i];
      } else if (!match->takes_value && has_inline_value) {
        throw UsageError("option " + arg + " takes no value");
      }
      match->set(value);
      continue;
    }
    if (next_positional >= positionals_.size())
      throw UsageError("unexpected argument '" + arg + "' (see --help)");
    *positionals_[next_positional++].out = arg;
  }
  if (next_positional < positionals_.size())
    throw UsageError("missing argument " + positionals_[next_positional].name + " (see --help)");
  return true;
}

std::string ArgParser::help() const {
  std::ostringstream os;
  os << "usage: jointscan " << usage_ << "\n\n" << description_ << "\n";
  if (!positionals_.empty()) {
    os << "\narguments:\n";
    for (const auto& p : positionals_) os << "  " << p.name << "\n      " << p.help << "\n";
  }
  os << "\noptions:\n";
  for (const auto& o : options_)
    os << "  " << o.name << (o.takes_value ? " " + o.metavar : "") << "\n      " << o.help << "\n";
  os << "  --help\n      show this help and exit\n";
  if (!epilog_.empty()) os << "\n" << epilog_ << "\n";
  return os.str();
}

}  // namespace jointscan::cli
