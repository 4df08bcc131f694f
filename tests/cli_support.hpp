#pragma once
// What the tests of the real binary share: quoting a path for its command line, counting
// the lines of its output, and the refusal every bad input must get (exit 2, one line on
// stderr containing the expected text, nothing on stdout).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <string>

#include "test_support.hpp"

namespace piezotune::testing_support {

inline std::string Quote(const std::filesystem::path& p) { return "'" + p.string() + "'"; }

inline long Lines(const std::string& text) { return std::count(text.begin(), text.end(), '\n'); }

inline void ExpectRefused(const CommandResult& r, const std::string& expect,
                          const std::string& what) {
  EXPECT_EQ(r.exit_code, 2) << what << "\n" << r.out << r.err;
  EXPECT_THAT(r.err, ::testing::HasSubstr(expect)) << what;
  EXPECT_EQ(Lines(r.err), 1) << what << "\n" << r.err;
  EXPECT_EQ(r.out, "") << what;
}

}  // namespace piezotune::testing_support
