// The library names the field of a bad value ("IdentificationOptions::max_delay = 9.
// Violated constraint: 0 <= max_delay <= 8"); the command line names the flag that set it
// ("--max-delay 9: expected 0 <= max_delay <= 8").
#include <string_view>

#include "command.hpp"

namespace piezotune::app {

namespace {

struct FieldFlag {
  std::string_view field, flag;
};

// Each library field a flag sets, with its flag; a field not listed keeps the library's words.
constexpr FieldFlag kFieldFlags[] = {
    {"IdentificationOptions::max_delay", "--max-delay"},
    {"IdentificationOptions::num_creep", "--creep"},
    {"IdentificationOptions::fixed", "--fix"},
    {"IdentifySettings::structure", "--structure"},
    {"IdentifySettings::armax", "--armax"},
    {"IdentifyRecords::intersample", "--intersample"},
    {"CheckSplit", "--split-check"},
};

// A message that begins with the field's name, which ends there ("<field>: ...", "<field> '...'").
bool NamesField(std::string_view message, std::string_view field) {
  return message.substr(0, field.size()) == field &&
         (message.size() == field.size() || message[field.size()] == ':' ||
          message[field.size()] == ' ');
}

}  // namespace

std::string FlagMessage(const InputError& error) {
  const std::string_view message = error.what();
  for (const auto& [field, flag] : kFieldFlags) {
    if (!error.field().empty() && error.field() == field)
      return std::string(flag) + " " + error.value() + ": expected " + error.condition();
    if (error.field().empty() && NamesField(message, field))
      return std::string(flag) + std::string(message.substr(field.size()));
  }
  return std::string(message);
}

}  // namespace piezotune::app
