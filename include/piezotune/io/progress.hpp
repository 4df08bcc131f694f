#pragma once
// Progress of long work on stderr. Results go to files or stdout;
// progress never does.
//
// On a terminal: one line redrawn in place (carriage return), at most every
// ProgressOptions::redraw_interval:
//   tune [##########----------]  50%  120/240  12.3 s  ETA 12.3 s  best 1.2e-2
// Not a terminal (a CI log, a pipe): a plain line at most every
// ProgressOptions::line_interval, plus a final one:
//   tune: 120/240 (50%), 12.3 s elapsed, ETA 12.3 s, best 1.2e-2
// ProgressMode::kSilent (--quiet) prints nothing. When the total is unknown (0), the
// bar and the ETA are left out and the count alone is shown.
//
// ETA = elapsed * (total - done) / done: the mean rate so far, which is what a batch of
// similar evaluations has. Update() may be called from any thread (it takes a lock),
// and cheaply: it only prints when the interval has passed.

#include <chrono>
#include <cstdint>
#include <functional>
#include <iosfwd>
#include <mutex>
#include <string>
#include <string_view>

namespace piezotune {

enum class ProgressMode {
  kAuto,      // kTerminal if stderr is a terminal (isatty), else kLines
  kTerminal,  // redrawn bar with ETA
  kLines,     // plain periodic lines
  kSilent,    // nothing (--quiet)
};

struct ProgressOptions {
  ProgressMode mode = ProgressMode::kAuto;
  double redraw_interval = 0.1;    // [s] between redraws on a terminal: smooth, not busy
  double line_interval = 5.0;      // [s] between plain lines: a readable CI log
  int bar_width = 24;              // [characters]
  std::ostream* stream = nullptr;  // nullptr: std::cerr
  // Seconds since an arbitrary origin; empty: std::chrono::steady_clock. Tests inject
  // a fake clock here.
  std::function<double()> clock;
  // Told of every Update and Increment before Finish (done, total, detail), in any mode,
  // under the progress lock, so one call at a time: for callers that show progress
  // themselves (the Python module's callbacks).
  std::function<void(std::int64_t done, std::int64_t total, std::string_view detail)> listener;
};

// The options for a command with a --quiet flag: kSilent if quiet, else kAuto.
ProgressOptions ProgressForCommand(bool quiet);

// Formats a duration for people: "0.4 s", "12.3 s", "2 min 05 s", "1 h 02 min".
std::string FormatDuration(double seconds);

class Progress {
 public:
  // `label` starts each line ("tune", "verify"); total = 0 when unknown.
  Progress(std::string label, std::int64_t total, ProgressOptions options = {});
  // Prints the final line (Finish) if it has not been printed.
  ~Progress();
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  // Sets the count of finished items and an optional short detail ("best 1.2e-2").
  void Update(std::int64_t done, std::string_view detail = {});
  // Adds one finished item.
  void Increment(std::string_view detail = {});
  // Prints the last state once (and ends the terminal line); later calls do nothing.
  void Finish(std::string_view detail = {});

  ProgressMode mode() const { return mode_; }  // resolved: never kAuto
  std::int64_t done() const;

 private:
  double Now() const;
  void PrintLocked(bool final_line);
  std::string TextLocked(bool terminal) const;

  std::string label_;
  std::int64_t total_;
  ProgressOptions options_;
  ProgressMode mode_;
  std::ostream* stream_;
  mutable std::mutex mutex_;
  std::int64_t done_ = 0;
  std::string detail_;
  double start_ = 0.0, last_print_ = 0.0;
  bool finished_ = false;
  std::size_t last_width_ = 0;  // terminal: length of the previous line, to blank it
};

}  // namespace piezotune
