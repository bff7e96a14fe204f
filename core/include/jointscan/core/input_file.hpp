#pragma once
// Reading a user's file defensively (docs/robustness.md): only a regular file of bounded size
// is opened, and an allocation that still fails while one is read is reported as that input
// being too large, an InputError, not an internal error.
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <new>
#include <sstream>
#include <stdexcept>
#include <string>
#include <system_error>

#include "jointscan/core/errors.hpp"

namespace jointscan {

// Numbers a reader accepts stay below this in magnitude, so that sums of their squares
// (distances, norms) and of their products (composed transforms) stay finite in double. It
// bounds representability, not scale: millimetres and metres are both far inside it.
constexpr double kMaxInputMagnitude = 1e150;

// Throws InputError naming `path` when it is a directory, a device or a pipe (reading one
// would fail, grow without end or block), or larger than `max_bytes`. `kind` says what the
// file should have been ("a pose file"). A missing file passes: opening it then fails.
inline void check_input_file(const std::string& path, const std::string& kind, std::uintmax_t max_bytes) {
  std::error_code ec;
  const auto status = std::filesystem::status(path, ec);
  if (std::filesystem::is_directory(status))
    throw InputError(located(path, 0, "is a directory, not " + kind));
  if (std::filesystem::exists(status) && !std::filesystem::is_regular_file(status))
    throw InputError(located(path, 0, "is not a regular file (a device or a pipe?), not " + kind));
  const std::uintmax_t size = std::filesystem::file_size(path, ec);
  if (!ec && size > max_bytes)
    throw InputError(located(path, 0, "is " + std::to_string(size) + " bytes, more than " + kind +
                                          " may have (" + std::to_string(max_bytes) + ")"));
}

// The whole text of a file that passes check_input_file; InputError naming `path` if it cannot
// be opened or read.
inline std::string read_input_text(const std::string& path, const std::string& kind, std::uintmax_t max_bytes) {
  check_input_file(path, kind, max_bytes);
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(located(path, 0, "cannot open " + kind));
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw InputError(located(path, 0, "read error"));
  return text.str();
}

// read(), with std::bad_alloc and std::length_error (the input is too large for memory)
// thrown as InputError naming `source`.
template <typename Read>
auto read_with_memory_errors_as_input_errors(const std::string& source, Read read) -> decltype(read()) {
  try {
    return read();
  } catch (const std::bad_alloc&) {
    throw InputError(located(source, 0, "too large to read into memory"));
  } catch (const std::length_error&) {
    throw InputError(located(source, 0, "too large to read into memory"));
  }
}

}  // namespace jointscan
