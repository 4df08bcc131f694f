#pragma once
// The one error type for bad input, in every layer: files and flags (the readers) and
// values (every Validate(), ParseSignal, Require). The message is one line naming the
// file and the line or JSON path where there is one, or the field
// ("TuningSpec::algorithm.global_evaluations = -5. Violated constraint: ..."), and what
// was expected; apps print it and exit with code 2. It derives from
// std::invalid_argument, so a caller that catches that catches it too.
// std::logic_error alone (never InputError) marks a programming error.
//
// A value that breaks a struct's rule (detail::Require) keeps its parts: field()
// ("TuningSpec::analysis.rounds"), value() ("101") and condition() ("0 <= rounds <= 100"),
// so that a reader names its own location for the field (a JSON path, a flag) with
// the rule's own words.

#include <stdexcept>
#include <string>

namespace piezotune {

class InputError : public std::invalid_argument {
 public:
  explicit InputError(const std::string& message);
  // "<file>: <location>: <message>" (location: "line 5" or a JSON path), the parts kept.
  InputError(std::string file, std::string location, const std::string& message);
  // "<field> = <value>. Violated constraint: <condition>", the parts kept.
  static InputError Field(std::string field, std::string value, std::string condition);

  const std::string& file() const { return file_; }          // "" when not given
  const std::string& location() const { return location_; }  // "" when not given
  const std::string& field() const { return field_; }        // "" unless from Field()
  const std::string& value() const { return value_; }
  const std::string& condition() const { return condition_; }

 private:
  std::string file_, location_, field_, value_, condition_;
};

}  // namespace piezotune
