#pragma once
// `verify`: does a gain table still meet its spec on a model? One row per column and
// requirement (issue 5 item 1).

#include <string>
#include <vector>

namespace piezotune::report {

struct VerifyRow {
  std::string column;       // gain-table column
  std::string requirement;  // "max_error_percent", "max_abs_u_V", "settling_time_s", ...
  std::string comparison;   // "<=" (achieved must not exceed) or ">=" (must reach)
  std::string unit;         // of required and achieved ("%", "V", "s", "Hz")
  double required = 0.0;
  double achieved = 0.0;    // worst case over the robust set; +inf (or -inf) when diverged
  double margin = 0.0;      // positive when met: required - achieved (<=), achieved - required (>=)
  bool pass = false;
};

struct VerifyResult {
  std::vector<VerifyRow> rows;
  bool all_pass = false;
  std::size_t scenarios = 0;  // closed-loop runs simulated
  double seconds = 0.0;       // wall time of the simulations
};

}  // namespace piezotune::report
