#pragma once
// The stability check of a fit (`identify --split-check`): the same fit on the first and
// on the second half of every fitting record, and each plant parameter's spread between
// the halves against what the halves' standard errors allow.
//
// Under the model (right structure, right delay, right inter-sample behaviour), the two
// halves are independent estimates of one value, so their difference has the standard
// error sqrt(se_1^2 + se_2^2). A spread beyond z times that, with z the two-sided 95 %
// point Bonferroni-corrected for the number of parameters compared (2.64 for 6), says
// the records are not described by the model within its stated uncertainty, and the
// check warns:
//   "dp moves 18 % between the halves, its 95 % interval allows 2.1 %: ..."
// A delay that differs between the halves is warned about too. Each half is fitted from
// the full fit's values, with the same options. The first half is the record cut at its
// middle; the second is the whole record scored from its middle on (Record::scored_from),
// so the plant enters it in the state the input before left it, not at rest.
#include <nlohmann/json.hpp>
#include <span>
#include <string>
#include <vector>

#include "piezotune/identification/grey_box.hpp"

namespace piezotune::identification {

struct SplitParameter {
  std::string name, unit;
  double full = 0.0, first = 0.0, second = 0.0;                              // estimates [SI]
  double first_std_error = kNotAvailable, second_std_error = kNotAvailable;  // sandwich [SI]
  double first_std_error_white = kNotAvailable,
         second_std_error_white = kNotAvailable;  // white [SI]
  double spread_percent = kNotAvailable;          // |first - second| / |full| [%]
  double allowed_percent = kNotAvailable;         // z sqrt(se_1^2 + se_2^2) / |full| [%]
  bool exceeds = false;
};

struct SplitCheck {
  std::vector<SplitParameter> parameters;  // the identifiable free plant parameters of the full fit
  int first_delay = 0, second_delay = 0;   // [samples]
  double z = 0.0;                          // the multiplier used
  std::vector<std::string> warnings;       // one sentence each; empty when stable
};

// Refits `fit`'s halves (at least options' minimum samples each, else InputError) with
// `options`, started from `full`'s parameters.
SplitCheck CheckSplit(std::span<const Record> fit, const IdentificationOptions& options,
                      const IdentificationResult& full);

// For model.json's fit_report ("split_check") and the terminal.
nlohmann::json SplitCheckToJson(const SplitCheck& check);
std::string FormatSplitCheck(const SplitCheck& check);

}  // namespace piezotune::identification
