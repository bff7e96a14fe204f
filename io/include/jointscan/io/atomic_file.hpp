#pragma once
// Output files are written completely or not at all (docs/file-formats.md): write a temporary sibling,
// then rename it over the target, which is atomic on POSIX file systems.
#include <functional>
#include <ostream>
#include <string>

namespace jointscan {

// Calls `write` on a stream to a temporary file next to `path`, then renames it to `path`.
// If `write` throws or the stream fails, the temporary is removed and nothing is left at
// `path` that was not there before. Throws InputError naming `path` when it cannot write.
void write_file_atomically(const std::string& path,
                           const std::function<void(std::ostream&)>& write,
                           bool binary = false);

}  // namespace jointscan
