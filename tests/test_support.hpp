#pragma once
// Shared test helpers: a temporary folder removed at the end of the test, and running
// the real `piezotune` binary with its exit code, stdout and stderr.

#include <sys/wait.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>

namespace piezotune::testing_support {

class TempDir {
 public:
  TempDir() {
    const auto base = std::filesystem::temp_directory_path();
    // Unique per process and instance; no global random state involved.
    static int counter = 0;
    path_ = base / ("piezotune_test_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() { std::filesystem::remove_all(path_); }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

 private:
  std::filesystem::path path_;
};

inline std::string ReadText(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

inline void WriteText(const std::filesystem::path& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

struct CommandResult {
  int exit_code = -1;
  std::string out, err;
};

// Runs `piezotune <arguments>` (arguments are passed to /bin/sh as written).
inline CommandResult RunPiezotune(const std::string& arguments) {
  const TempDir scratch;
  const auto out = scratch / "stdout", err = scratch / "stderr";
  const std::string command = std::string("'") + PIEZOTUNE_BINARY + "' " + arguments + " >'" +
                              out.string() + "' 2>'" + err.string() + "' </dev/null";
  const int status = std::system(command.c_str());
  CommandResult r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = ReadText(out);
  r.err = ReadText(err);
  return r;
}

inline std::string DataFile(const std::string& name) {
  return std::string(PIEZOTUNE_SOURCE_DIR) + "/data/" + name;
}

}  // namespace piezotune::testing_support
