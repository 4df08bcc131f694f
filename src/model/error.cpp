#include "piezotune/error.hpp"

namespace piezotune {

InputError::InputError(const std::string& message) : std::invalid_argument(message) {}

InputError::InputError(std::string file, std::string location, const std::string& message)
    : std::invalid_argument(file + ": " + (location.empty() ? "" : location + ": ") + message),
      file_(std::move(file)),
      location_(std::move(location)) {}

InputError InputError::Field(std::string field, std::string value, std::string condition) {
  InputError e(field + " = " + value + ". Violated constraint: " + condition);
  e.field_ = std::move(field);
  e.value_ = std::move(value);
  e.condition_ = std::move(condition);
  return e;
}

}  // namespace piezotune
