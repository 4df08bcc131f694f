#include "piezotune/error.hpp"

namespace piezotune {

InputError::InputError(const std::string& message) : std::invalid_argument(message) {}

InputError::InputError(std::string file, std::string location, const std::string& message)
    : std::invalid_argument(file + ": " + (location.empty() ? "" : location + ": ") + message),
      file_(std::move(file)),
      location_(std::move(location)) {}

}  // namespace piezotune
