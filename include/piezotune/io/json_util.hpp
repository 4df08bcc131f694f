#pragma once
// Reading JSON with errors that name the file and the JSON path:
//   "spec.json: /references/0/frequency: expected a number > 0, got -3"

#include <cstdint>
#include <filesystem>
#include <functional>
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "piezotune/error.hpp"
#include "piezotune/model/plant_parameters.hpp"

namespace piezotune {

// Parses a file; a syntax error names file, line and column.
nlohmann::json ParseJsonFile(const std::filesystem::path& path);

// A read-only view of one JSON value with its file and path, for typed access.
class JsonView {
 public:
  JsonView(const nlohmann::json& value, std::string file, std::string path = "")
      : value_(&value), file_(std::move(file)), path_(std::move(path)) {}

  const nlohmann::json& value() const { return *value_; }
  const std::string& file() const { return file_; }
  const std::string& path() const { return path_; }
  bool has(const std::string& key) const;
  JsonView at(const std::string& key) const;                   // required member
  std::optional<JsonView> find(const std::string& key) const;  // optional member
  std::vector<JsonView> elements() const;                      // array elements
  std::size_t size() const;

  double number() const;  // finite number
  double number_in(double lo, double hi, const std::string& condition) const;
  double positive() const;
  // An amplifier range: a number U > 0 (meaning [-U, U]) or [min, max] with min < max.
  VoltageRange voltage_range() const;
  std::int64_t integer() const;
  int count() const;  // an integer that fits an int (the struct's Validate() bounds it)
  std::string string() const;
  bool boolean() const;
  void require_object() const;
  // Throws InputError "<file>: <path>: <message>".
  [[noreturn]] void Fail(const std::string& message) const;

  // Shorthand for members.
  double number(const std::string& key) const { return at(key).number(); }
  double positive(const std::string& key) const { return at(key).positive(); }
  double number_or(const std::string& key, double fallback) const;
  std::string string(const std::string& key) const { return at(key).string(); }
  std::string string_or(const std::string& key, const std::string& fallback) const;
  bool boolean_or(const std::string& key, bool fallback) const;
  std::int64_t integer_or(const std::string& key, std::int64_t fallback) const;

 private:
  const nlohmann::json* value_;
  std::string file_, path_;
};

// Fails naming the first key of the object `view` that is not in `known` (a typo must
// not be ignored silently).
void CheckUnknownKeys(const JsonView& view, std::initializer_list<const char*> known);
void CheckUnknownKeys(const JsonView& view, std::span<const char* const> known);

// A field's value by its type, for the readers that go through a struct's field list
// (VisitFields): a finite number, an int, a boolean, a list of numbers. Enums are read by
// their own overloads beside the reader.
void ReadValue(const JsonView& v, double& out);
void ReadValue(const JsonView& v, int& out);
void ReadValue(const JsonView& v, bool& out);
void ReadValue(const JsonView& v, std::optional<double>& out);
void ReadValue(const JsonView& v, std::vector<double>& out);

// A struct field that a reader fills from another place of the file than its name says:
// {"delays", "/measurement/delay"}, {"columns", "/references"}; `field` is the field's
// path in the struct, parts joined by "/" ("delays/0": the first delay).
struct FieldPath {
  const char* field;
  const char* path;
};

// Runs `validate` (the Validate() of the struct a reader filled from `view`) and reports a
// broken rule where its field is in the file: the field "Struct::a.b[2].c" at
// <view's path>/a/b/2/c, its first part renamed by `paths` when listed there, as
// "<file>: <path>: expected <condition>, got <value>". The rule and its words stay in
// Validate(); a reader checks only the shape.
void ValidateAt(const JsonView& view, const std::function<void()>& validate,
                std::initializer_list<FieldPath> paths = {});

// Checks the schema id and version of a document, and that its "units" (if any) says SI;
// fails naming /schema, /version or /units.
void RequireSchema(const JsonView& root, const std::string& schema, int max_version);

// The toolkit's version string ("0.1.0").
std::string ToolkitVersion();

// A number for output: finite values as they are, non-finite as null (metrics only;
// gains and parameters are refused by their writers instead).
nlohmann::json NumberOrNull(double value);

// A range as the files write it: U when symmetric, else [min, max].
nlohmann::json VoltageRangeJson(const VoltageRange& range);

}  // namespace piezotune
