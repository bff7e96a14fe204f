#pragma once
// Shared by the tests: paths to data, running the jointscan executable, temp folders.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

namespace jointscan::test {

// JOINTSCAN_SHARED_DATA_DIR/<relative>, or "" when the shared data is absent (call GTEST_SKIP then).
inline std::string shared_data(const std::string& relative) {
  const std::filesystem::path p = std::filesystem::path(JOINTSCAN_SHARED_DATA_DIR) / relative;
  return std::filesystem::exists(p) ? p.string() : std::string();
}

inline std::string testdata(const std::string& relative) {
  return (std::filesystem::path(JOINTSCAN_TESTDATA_DIR) / relative).string();
}

// An object description of a drawer (docs/file-formats.md#object-description-json): a cabinet
// shell of three boxes, the drawer of two sliding along `axis` (JSON array text, as given: the
// reader normalises it) over 0 to 0.35 m.
inline std::string drawer_description(const std::string& axis = "[0, -1, 0]") {
  return R"({"name": "drawer", "units": "m",
    "base": {"meshes": [{"box": {"min": [-0.3, 0, 0], "max": [0.3, 0.5, 0.02]}},
                        {"box": {"min": [-0.3, 0.48, 0], "max": [0.3, 0.5, 0.3]}},
                        {"box": {"min": [-0.3, 0, 0.28], "max": [0.3, 0.5, 0.3]}}]},
    "moving": {"meshes": [{"box": {"min": [-0.25, 0.01, 0.03], "max": [0.25, 0.45, 0.2]}},
                          {"box": {"min": [-0.29, -0.02, 0.02], "max": [0.29, 0.01, 0.27]}}]},
    "joint": {"type": "prismatic", "axis": )" +
         axis + R"(, "range": [0, 0.35]},
    "view": {"direction": [0.4, -1, 0.9]}})";
}

// A fresh empty folder under the system temp dir, removed when the object dies.
class TempDir {
 public:
  explicit TempDir(const std::string& tag) {
    path_ = std::filesystem::temp_directory_path() /
            ("jointscan_test_" + tag + "_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
             "_" + std::to_string(reinterpret_cast<std::uintptr_t>(this)));
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() { std::filesystem::remove_all(path_); }
  const std::filesystem::path& path() const { return path_; }
  std::string file(const std::string& name) const { return (path_ / name).string(); }

 private:
  std::filesystem::path path_;
};

struct CommandResult {
  int exit_code = -1;
  std::string out;  // stdout
  std::string err;  // stderr
};

// Runs `jointscan ARGS` (ARGS already shell-quoted) and captures stdout, stderr, exit code.
inline CommandResult run_jointscan(const std::string& args) {
  const auto dir = std::filesystem::temp_directory_path();
  const std::string tag = std::to_string(reinterpret_cast<std::uintptr_t>(&args)) + "_" +
                          std::to_string(::getpid());
  const std::string out_file = (dir / ("js_out_" + tag)).string();
  const std::string err_file = (dir / ("js_err_" + tag)).string();
  const std::string cmd = std::string("\"") + JOINTSCAN_EXE + "\" " + args + " >" + out_file +
                          " 2>" + err_file + " </dev/null";
  const int status = std::system(cmd.c_str());
  auto slurp = [](const std::string& f) {
    std::string s;
    if (FILE* fp = std::fopen(f.c_str(), "rb")) {
      char buf[65536];
      std::size_t n;
      while ((n = std::fread(buf, 1, sizeof buf, fp)) > 0) s.append(buf, n);
      std::fclose(fp);
    }
    std::remove(f.c_str());
    return s;
  };
  CommandResult r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = slurp(out_file);
  r.err = slurp(err_file);
  return r;
}

}  // namespace jointscan::test
