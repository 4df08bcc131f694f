// Atomic writes: a reader never sees a half-written file, even when the
// writer is killed with SIGKILL at any moment, and a failed write leaves the old file.
#include "piezotune/io/atomic_file.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <limits>
#include <string>
#include <thread>

#include "../test_support.hpp"
#include "piezotune/error.hpp"
#include "piezotune/io/gain_table.hpp"

namespace piezotune {
namespace {

using testing_support::ReadText;
using testing_support::TempDir;

TEST(AtomicFileTest, ReplacesTheTargetWithReadableContentAndLeavesNoTemporary) {
  const TempDir dir;
  const auto target = dir / "gains.json";
  WriteFileAtomically(target, "old");
  WriteFileAtomically(target, "new content");
  EXPECT_EQ(ReadText(target), "new content");
  struct stat info {};
  ASSERT_EQ(::stat(target.c_str(), &info), 0);
  EXPECT_EQ(info.st_mode & 0777, 0644u);
  int entries = 0;
  for ([[maybe_unused]] const auto& entry : std::filesystem::directory_iterator(dir.path()))
    ++entries;
  EXPECT_EQ(entries, 1);
}

TEST(AtomicFileTest, AFailedWriteNamesThePathAndKeepsWhatWasThere) {
  const TempDir dir;
  const auto missing = dir / "no_such_folder" / "gains.json";
  try {
    WriteFileAtomically(missing, "x");
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(),
                ::testing::HasSubstr(missing.string() + ": cannot create a temporary file"));
  }
  // A target that is a folder: the rename fails, the temporary is removed, the folder stays.
  const auto folder = dir / "taken";
  std::filesystem::create_directory(folder);
  WriteFileAtomically(folder / "inside.txt", "kept");
  EXPECT_THROW(WriteFileAtomically(folder, "x"), InputError);
  EXPECT_EQ(ReadText(folder / "inside.txt"), "kept");
  int entries = 0;
  for ([[maybe_unused]] const auto& entry : std::filesystem::directory_iterator(dir.path()))
    ++entries;
  EXPECT_EQ(entries, 1);  // only the folder: no temporary left behind
}

TEST(AtomicFileTest, SigkillAtAnyMomentLeavesOneWholeVersion) {
  const TempDir dir;
  const auto target = dir / "table.json";
  // Two versions of 8 MiB each, large enough that the kills below land
  // inside writes, fsyncs and renames as well as between them.
  const std::string a(8u << 20, 'a'), b(8u << 20, 'b');
  WriteFileAtomically(target, a);
  int kills_inside_a_run = 0;
  for (int round = 0; round < 12; ++round) {
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      for (int i = 0;; ++i) WriteFileAtomically(target, i % 2 == 0 ? b : a);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(3 + 7 * round));
    ASSERT_EQ(::kill(pid, SIGKILL), 0);
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    if (WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL) ++kills_inside_a_run;
    const std::string now = ReadText(target);
    ASSERT_TRUE(now == a || now == b)
        << "round " << round << ": " << now.size() << " bytes, mixed or truncated";
  }
  EXPECT_EQ(kills_inside_a_run, 12);
}

TEST(AtomicFileTest, TheGainTableWriterRefusesNonFiniteGainsAndKeepsTheOldTable) {
  const TempDir dir;
  const auto target = dir / "gains.json";
  GainTable table;
  table.sample_time = 2e-4;
  table.saturation = 10.0;
  GainColumn column;
  column.name = "10Hz";
  column.reference = ParseSignal("sine:amplitude=5e-05,frequency=10", "test");
  column.gains = {1e3, 1e4, 100.0, 100.0, 0.5};
  table.columns.push_back(column);
  WriteGainTable(target, table);
  const std::string good = ReadText(target);
  for (const double bad :
       {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity()}) {
    GainTable broken = table;
    broken.columns[0].gains.gamma = bad;
    EXPECT_THAT([&] { WriteGainTable(target, broken); },
                ::testing::ThrowsMessage<InputError>(
                    ::testing::HasSubstr("/columns/0/gains/gamma: refusing")));
    broken = table;
    broken.sample_time = bad;
    EXPECT_THAT(
        [&] { WriteGainTable(target, broken); },
        ::testing::ThrowsMessage<InputError>(::testing::HasSubstr("/sample_time: refusing")));
  }
  EXPECT_EQ(ReadText(target), good);
  EXPECT_EQ(ReadGainTable(target).columns.at(0).gains.gamma, 0.5);
}

}  // namespace
}  // namespace piezotune
