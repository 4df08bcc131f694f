#include "piezotune/io/progress.hpp"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <limits>
#include <sstream>

namespace piezotune {

namespace {

double SteadySeconds() {
  using Clock = std::chrono::steady_clock;
  return std::chrono::duration<double>(Clock::now().time_since_epoch()).count();
}

}  // namespace

ProgressOptions ProgressForCommand(bool quiet) {
  ProgressOptions options;
  options.mode = quiet ? ProgressMode::kSilent : ProgressMode::kAuto;
  return options;
}

std::string FormatDuration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "?";
  char text[48];
  if (seconds < 60.0) {
    std::snprintf(text, sizeof text, "%.1f s", seconds);
  } else if (seconds < 3600.0) {
    const long total = std::lround(seconds);
    std::snprintf(text, sizeof text, "%ld min %02ld s", total / 60, total % 60);
  } else {
    const long minutes = std::lround(seconds / 60.0);
    std::snprintf(text, sizeof text, "%ld h %02ld min", minutes / 60, minutes % 60);
  }
  return text;
}

Progress::Progress(std::string label, std::int64_t total, ProgressOptions options)
    : label_(std::move(label)),
      total_(std::max<std::int64_t>(total, 0)),
      options_(std::move(options)) {
  stream_ = options_.stream ? options_.stream : &std::cerr;
  mode_ = options_.mode;
  if (mode_ == ProgressMode::kAuto)
    mode_ = ::isatty(STDERR_FILENO) ? ProgressMode::kTerminal : ProgressMode::kLines;
  start_ = Now();
  // A terminal shows the first update at once; plain lines wait one interval, so
  // work shorter than that prints only its final line.
  last_print_ =
      mode_ == ProgressMode::kTerminal ? -std::numeric_limits<double>::infinity() : start_;
}

Progress::~Progress() { Finish(); }

double Progress::Now() const { return options_.clock ? options_.clock() : SteadySeconds(); }

std::int64_t Progress::done() const {
  std::lock_guard lock(mutex_);
  return done_;
}

void Progress::Update(std::int64_t done, std::string_view detail) {
  std::lock_guard lock(mutex_);
  if (options_.listener && !finished_) options_.listener(done, total_, detail);
  if (finished_ || mode_ == ProgressMode::kSilent) {
    done_ = done;
    return;
  }
  done_ = done;
  if (!detail.empty()) detail_ = std::string(detail);
  const double now = Now();
  const double interval =
      mode_ == ProgressMode::kTerminal ? options_.redraw_interval : options_.line_interval;
  if (now - last_print_ < interval) return;
  last_print_ = now;
  PrintLocked(false);
}

void Progress::Increment(std::string_view detail) {
  std::int64_t next;
  {
    std::lock_guard lock(mutex_);
    next = done_ + 1;
  }
  Update(next, detail);
}

void Progress::Finish(std::string_view detail) {
  std::lock_guard lock(mutex_);
  if (finished_) return;
  finished_ = true;
  if (mode_ == ProgressMode::kSilent) return;
  if (!detail.empty()) detail_ = std::string(detail);
  PrintLocked(true);
}

std::string Progress::TextLocked(bool terminal) const {
  const double elapsed = std::max(0.0, Now() - start_);
  const bool known = total_ > 0;
  const double fraction =
      known ? std::clamp(static_cast<double>(done_) / static_cast<double>(total_), 0.0, 1.0) : 0.0;
  std::string eta = "?";
  if (known && done_ > 0)
    eta = FormatDuration(elapsed * static_cast<double>(std::max<std::int64_t>(total_ - done_, 0)) /
                         static_cast<double>(done_));
  std::ostringstream out;
  char percent[16];
  std::snprintf(percent, sizeof percent, "%3d%%", static_cast<int>(std::floor(100.0 * fraction)));
  if (terminal) {
    out << label_ << ' ';
    if (known) {
      const int width = std::max(options_.bar_width, 1);
      const int filled = static_cast<int>(std::floor(fraction * width));
      out << '[' << std::string(filled, '#') << std::string(width - filled, '-') << "] " << percent
          << "  " << done_ << '/' << total_ << "  " << FormatDuration(elapsed) << "  ETA " << eta;
    } else {
      out << done_ << "  " << FormatDuration(elapsed);
    }
    if (!detail_.empty()) out << "  " << detail_;
  } else {
    out << label_ << ": " << done_;
    if (known)
      out << '/' << total_ << " (" << static_cast<int>(std::floor(100.0 * fraction)) << "%)";
    out << ", " << FormatDuration(elapsed) << " elapsed";
    if (known) out << ", ETA " << eta;
    if (!detail_.empty()) out << ", " << detail_;
  }
  return out.str();
}

void Progress::PrintLocked(bool final_line) {
  if (mode_ == ProgressMode::kTerminal) {
    std::string text = TextLocked(true);
    const std::size_t width = text.size();
    if (width < last_width_) text.append(last_width_ - width, ' ');  // blank the old tail
    last_width_ = width;
    *stream_ << '\r' << text;
    if (final_line) *stream_ << '\n';
  } else {
    *stream_ << TextLocked(false) << '\n';
  }
  stream_->flush();
}

}  // namespace piezotune
