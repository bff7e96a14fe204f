#include "jointscan/io/atomic_file.hpp"

#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>

#include "jointscan/core/errors.hpp"

namespace jointscan {

void write_file_atomically(const std::string& path,
                           const std::function<void(std::ostream&)>& write, bool binary) {
  const std::string tmp = path + ".tmp." + std::to_string(::getpid());
  try {
    {
      std::ofstream out(tmp, binary ? std::ios::binary | std::ios::trunc : std::ios::trunc);
      if (!out) throw InputError(located(path, 0, "cannot open for writing"));
      write(out);
      out.flush();
      if (!out) throw InputError(located(path, 0, "write failed (disk full?)"));
    }
    std::error_code ec;
    std::filesystem::rename(tmp, path, ec);
    if (ec) throw InputError(located(path, 0, "cannot rename into place: " + ec.message()));
  } catch (...) {
    std::remove(tmp.c_str());
    throw;
  }
}

}  // namespace jointscan
