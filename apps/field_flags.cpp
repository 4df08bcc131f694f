// The library names the field of a bad value ("IdentificationOptions::max_delay = 9.
// Violated constraint: 0 <= max_delay <= 8"); the command line names the flag that set it
// ("--max-delay 9: expected 0 <= max_delay <= 8"), and a record file's message names the
// flag of a column or unit ("or give --time-unit") where the library names the field.
#include <cctype>
#include <string>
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
    {"FrfOptions::from", "--band"},
    {"FrfOptions::to", "--band"},
    {"FrfOptions::resolution", "--resolution"},
};

// The record reader's fields (CsvOptions), which its messages name within the text
// ("or give time_unit"): each whole word is replaced by its flag ("or give --time-unit").
constexpr FieldFlag kRecordFieldFlags[] = {
    {"time_column", "--time-col"},     {"input_column", "--input-col"},
    {"output_column", "--output-col"}, {"time_unit", "--time-unit"},
    {"input_unit", "--input-unit"},    {"output_unit", "--output-unit"},
};

bool IsWordCharacter(char c) {
  return std::isalnum(static_cast<unsigned char>(c)) != 0 || c == '_';
}

// `text` with each record field that stands as a word replaced by its flag.
std::string WithRecordFlags(std::string text) {
  for (const auto& [field, flag] : kRecordFieldFlags)
    for (std::size_t at = text.find(field); at != std::string::npos; at = text.find(field, at)) {
      const std::size_t end = at + field.size();
      if ((at > 0 && IsWordCharacter(text[at - 1])) ||
          (end < text.size() && IsWordCharacter(text[end]))) {
        at = end;
        continue;
      }
      text.replace(at, field.size(), flag);
      at += flag.size();
    }
  return text;
}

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
  if (error.file().empty()) return std::string(message);
  // A file's message: the fields in the text after "<file>: <location>: ".
  const std::size_t prefix =
      error.file().size() + 2 + (error.location().empty() ? 0 : error.location().size() + 2);
  return std::string(message.substr(0, prefix)) +
         WithRecordFlags(std::string(message.substr(prefix)));
}

}  // namespace piezotune::app
