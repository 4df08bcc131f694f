#pragma once
// Shared test helpers: a temporary folder removed at the end of the test, and running
// the real `piezotune` binary with its exit code, stdout and stderr, in the foreground
// (optionally with its peak memory) or in the background (to signal it mid-run).

#include <fcntl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace piezotune::testing_support {

class TempDir {
 public:
  TempDir() {
    const auto base = std::filesystem::temp_directory_path();
    // Unique per process and instance; no global random state involved.
    static int counter = 0;
    path_ =
        base / ("piezotune_test_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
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

// Starts `piezotune <arguments>` (no shell) with stdout and stderr both going to `log`
// and stdin from /dev/null; returns its pid, to be waited for by the caller.
inline pid_t SpawnPiezotune(const std::vector<std::string>& arguments,
                            const std::filesystem::path& log) {
  std::vector<std::string> words{PIEZOTUNE_BINARY};
  words.insert(words.end(), arguments.begin(), arguments.end());
  std::vector<char*> argv;
  for (std::string& w : words) argv.push_back(w.data());
  argv.push_back(nullptr);
  const pid_t pid = ::fork();
  if (pid == 0) {
    const int out = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int in = ::open("/dev/null", O_RDONLY);
    if (out < 0 || in < 0) ::_exit(126);
    ::dup2(in, STDIN_FILENO);
    ::dup2(out, STDOUT_FILENO);
    ::dup2(out, STDERR_FILENO);
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  return pid;
}

struct ChildOutcome {
  int exit_code = -1;    // -1 unless it exited
  int signal = 0;        // the signal that ended it, if any
  long max_rss_kib = 0;  // peak resident memory of the child
};

inline ChildOutcome WaitForChild(pid_t pid) {
  int status = 0;
  struct rusage usage {};
  ChildOutcome outcome;
  if (::wait4(pid, &status, 0, &usage) != pid) return outcome;
  if (WIFEXITED(status)) outcome.exit_code = WEXITSTATUS(status);
  if (WIFSIGNALED(status)) outcome.signal = WTERMSIG(status);
  outcome.max_rss_kib = usage.ru_maxrss;
  return outcome;
}

// Polls `log` every 20 ms until `ready(text)` holds; false after `seconds`.
inline bool WaitForLog(const std::filesystem::path& log,
                       const std::function<bool(const std::string&)>& ready, double seconds) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < deadline) {
    if (ready(ReadText(log))) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return ready(ReadText(log));
}

// Whether this test binary (and so the piezotune binary, built with it) runs under a
// sanitizer, whose shadow memory and quarantine make memory figures meaningless.
constexpr bool kUnderSanitizer =
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
    true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
    true;
#else
    false;
#endif
#else
    false;
#endif

inline std::string DataFile(const std::string& name) {
  return std::string(PIEZOTUNE_SOURCE_DIR) + "/data/" + name;
}

}  // namespace piezotune::testing_support
