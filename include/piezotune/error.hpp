#pragma once
// The one error type for bad input, in every layer: files and flags (the readers) and
// values (every Validate(), ParseSignal, Require). The message is one line naming the
// file and the line or JSON path where there is one, or the field
// ("TuningSpec::algorithm.global_evaluations = -5. Violated constraint: ..."), and what
// was expected; apps print it and exit with code 2. It derives from
// std::invalid_argument, so a caller that catches that catches it too.
// std::logic_error alone (never InputError) marks a programming error.

#include <stdexcept>
#include <string>

namespace piezotune {

class InputError : public std::invalid_argument {
 public:
  explicit InputError(const std::string& message);
  // "<file>: <location>: <message>" (location: "line 5" or a JSON path), the parts kept.
  InputError(std::string file, std::string location, const std::string& message);
  const std::string& file() const { return file_; }          // "" when not given
  const std::string& location() const { return location_; }  // "" when not given

 private:
  std::string file_, location_;
};

}  // namespace piezotune
