#pragma once
// The three ways a jointscan command can fail, mapped to the exit codes of docs/cli.md by apps/.
// Every library throws these; only apps/ turns them into exit codes and messages.
#include <stdexcept>
#include <string>

namespace jointscan {

// Exit 2: an input file is missing, unreadable or invalid. The message names the file
// (and the line, where there is one) and what is wrong.
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Exit 2: the command line itself is wrong (unknown option, missing or bad value).
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Exit 1: the input was read but no acceptable result exists (e.g. degenerate motion).
class NoResultError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// "file:line: what" (line 0 means the whole file: "file: what").
inline std::string located(const std::string& file, int line, const std::string& what) {
  return line > 0 ? file + ":" + std::to_string(line) + ": " + what : file + ": " + what;
}

}  // namespace jointscan
