#pragma once
// Bad user input (files, flags). The message is one line naming the file and the
// line or JSON path, and what was expected; apps print it and exit with code 2.

#include <stdexcept>
#include <string>

namespace piezotune {

class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace piezotune
