#include "piezotune/io/progress.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <sstream>
#include <string>
#include <vector>

namespace piezotune {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

// A clock the test moves by hand, so the intervals and the ETA are exact.
struct FakeClock {
  double now = 100.0;
};

ProgressOptions Options(ProgressMode mode, std::ostream& out, FakeClock& clock) {
  ProgressOptions o;
  o.mode = mode;
  o.stream = &out;
  o.clock = [&clock] { return clock.now; };
  o.bar_width = 10;
  return o;
}

TEST(ProgressTest, PlainLinesArePeriodicWithEtaFromTheMeanRate) {
  std::ostringstream out;
  FakeClock clock;
  {
    Progress progress("tune", 40, Options(ProgressMode::kLines, out, clock));
    clock.now += 1.0;
    progress.Update(4);  // before line_interval (5 s): nothing
    EXPECT_EQ(out.str(), "");
    clock.now += 9.0;  // 10 s elapsed, 10 of 40 done: 30 s to go at the mean rate
    progress.Update(10, "best 1.2e-02");
    EXPECT_EQ(out.str(), "tune: 10/40 (25%), 10.0 s elapsed, ETA 30.0 s, best 1.2e-02\n");
    clock.now += 1.0;
    progress.Update(11);  // within the interval again: nothing new
    EXPECT_EQ(out.str(), "tune: 10/40 (25%), 10.0 s elapsed, ETA 30.0 s, best 1.2e-02\n");
  }  // the destructor prints the final state
  EXPECT_THAT(out.str(), HasSubstr("tune: 11/40 (27%), 11.0 s elapsed"));
  EXPECT_THAT(out.str(), Not(HasSubstr("\r")));
}

TEST(ProgressTest, TerminalRedrawsOneLineWithABar) {
  std::ostringstream out;
  FakeClock clock;
  Progress progress("verify", 4, Options(ProgressMode::kTerminal, out, clock));
  clock.now += 2.0;
  progress.Update(2);
  EXPECT_EQ(out.str(), "\rverify [#####-----]  50%  2/4  2.0 s  ETA 2.0 s");
  progress.Finish();
  const std::string text = out.str();
  EXPECT_THAT(text, HasSubstr("\rverify [#####-----]  50%"));
  EXPECT_EQ(text.back(), '\n');  // Finish ends the terminal line
  progress.Finish();             // once only
  EXPECT_EQ(out.str(), text);
}

TEST(ProgressTest, TerminalBlanksTheTailOfALongerPreviousLine) {
  std::ostringstream out;
  FakeClock clock;
  Progress progress("x", 0, Options(ProgressMode::kTerminal, out, clock));
  progress.Update(1, "a long detail text");
  clock.now += 1.0;
  progress.Update(2, "short");
  const std::string text = out.str();
  const std::string second = text.substr(text.rfind('\r'));
  const std::string first = text.substr(0, text.rfind('\r'));
  EXPECT_EQ(second.size(), first.size());  // padded with blanks to the old width
  EXPECT_THAT(second, HasSubstr("x 2  1.0 s  short"));
  EXPECT_THAT(second, Not(HasSubstr("ETA")));  // unknown total: no ETA
}

TEST(ProgressTest, SilentPrintsNothing) {
  std::ostringstream out;
  FakeClock clock;
  {
    Progress progress("tune", 10, Options(ProgressMode::kSilent, out, clock));
    clock.now += 60.0;
    progress.Update(5);
    progress.Finish("done");
    EXPECT_EQ(progress.done(), 5);
  }
  EXPECT_EQ(out.str(), "");
  EXPECT_EQ(ProgressForCommand(true).mode, ProgressMode::kSilent);
  EXPECT_EQ(ProgressForCommand(false).mode, ProgressMode::kAuto);
}

TEST(ProgressTest, AutoResolvesToAConcreteMode) {
  std::ostringstream out;
  FakeClock clock;
  Progress progress("x", 1, Options(ProgressMode::kAuto, out, clock));
  EXPECT_NE(progress.mode(), ProgressMode::kAuto);
}

TEST(ProgressTest, TheListenerHearsEveryUpdateBeforeFinishEvenWhenSilent) {
  std::ostringstream out;
  FakeClock clock;
  ProgressOptions options = Options(ProgressMode::kSilent, out, clock);
  std::vector<std::string> heard;
  options.listener = [&](std::int64_t done, std::int64_t total, std::string_view detail) {
    heard.push_back(std::to_string(done) + "/" + std::to_string(total) + " " + std::string(detail));
  };
  {
    Progress progress("x", 4, options);
    progress.Update(1, "a");
    progress.Increment("b");
    progress.Finish("end");
    progress.Update(3, "late");  // after Finish: not told
  }
  EXPECT_EQ(heard, (std::vector<std::string>{"1/4 a", "2/4 b"}));
  EXPECT_EQ(out.str(), "");
}

TEST(ProgressTest, FormatsDurationsForPeople) {
  EXPECT_EQ(FormatDuration(0.42), "0.4 s");
  EXPECT_EQ(FormatDuration(125.0), "2 min 05 s");
  EXPECT_EQ(FormatDuration(3720.0), "1 h 02 min");
  EXPECT_EQ(FormatDuration(-1.0), "?");
}

}  // namespace
}  // namespace piezotune
