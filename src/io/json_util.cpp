#include "piezotune/io/json_util.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "piezotune/io/atomic_file.hpp"
#include "piezotune/model/constraint.hpp"

#ifndef PIEZOTUNE_VERSION
#define PIEZOTUNE_VERSION "0.0.0"
#endif

namespace piezotune {

namespace {
std::string Describe(const nlohmann::json& v) {
  std::string text = v.dump();
  if (text.size() > 40) text = text.substr(0, 37) + "...";
  return text;
}
}  // namespace

nlohmann::json ParseJsonFile(const std::filesystem::path& path) {
  const std::string text = ReadWholeFile(path);
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    // Translate the byte offset into line and column.
    std::size_t line = 1, column = 1;
    const std::size_t end = std::min<std::size_t>(e.byte == 0 ? 0 : e.byte - 1, text.size());
    for (std::size_t i = 0; i < end; ++i) {
      if (text[i] == '\n') {
        ++line;
        column = 1;
      } else {
        ++column;
      }
    }
    std::string what = e.what();
    const auto pos = what.find("syntax error");
    if (pos != std::string::npos) what = what.substr(pos);
    throw InputError(path.string() + ": line " + std::to_string(line) + ", column " +
                     std::to_string(column) + ": invalid JSON (" + what + ")");
  }
}

void JsonView::Fail(const std::string& message) const {
  throw InputError(file_ + ": " + (path_.empty() ? "/" : path_) + ": " + message);
}

bool JsonView::has(const std::string& key) const {
  return value_->is_object() && value_->contains(key);
}

void JsonView::require_object() const {
  if (!value_->is_object()) Fail("expected an object, got " + Describe(*value_));
}

JsonView JsonView::at(const std::string& key) const {
  require_object();
  const auto it = value_->find(key);
  if (it == value_->end()) JsonView(*value_, file_, path_ + "/" + key).Fail("missing field");
  return JsonView(*it, file_, path_ + "/" + key);
}

std::optional<JsonView> JsonView::find(const std::string& key) const {
  require_object();
  const auto it = value_->find(key);
  if (it == value_->end() || it->is_null()) return std::nullopt;
  return JsonView(*it, file_, path_ + "/" + key);
}

std::vector<JsonView> JsonView::elements() const {
  if (!value_->is_array()) Fail("expected an array, got " + Describe(*value_));
  std::vector<JsonView> out;
  for (std::size_t i = 0; i < value_->size(); ++i)
    out.emplace_back((*value_)[i], file_, path_ + "/" + std::to_string(i));
  return out;
}

std::size_t JsonView::size() const { return value_->size(); }

double JsonView::number() const {
  if (!value_->is_number()) Fail("expected a number, got " + Describe(*value_));
  const double v = value_->get<double>();
  if (!std::isfinite(v)) Fail("expected a finite number");
  return v;
}

double JsonView::number_in(double lo, double hi, const std::string& condition) const {
  const double v = number();
  if (!(v >= lo && v <= hi)) Fail("expected " + condition + ", got " + FormatNumber(v));
  return v;
}

double JsonView::positive() const {
  const double v = number();
  if (!(v > 0.0)) Fail("expected a number > 0, got " + FormatNumber(v));
  return v;
}

VoltageRange JsonView::voltage_range() const {
  if (!value_->is_array()) return VoltageRange(positive());
  const std::vector<JsonView> ends = elements();
  if (ends.size() != 2)
    Fail("expected a number U > 0 or [min, max], got an array of " + std::to_string(ends.size()));
  const VoltageRange range(ends[0].number(), ends[1].number());
  if (!range.valid())
    Fail("expected [min, max] with min < max, got [" + FormatNumber(range.min) + ", " +
         FormatNumber(range.max) + "]");
  return range;
}

nlohmann::json VoltageRangeJson(const VoltageRange& range) {
  if (range.symmetric()) return range.max;
  return nlohmann::json::array({range.min, range.max});
}

std::int64_t JsonView::integer() const {
  if (!value_->is_number_integer()) Fail("expected an integer, got " + Describe(*value_));
  return value_->get<std::int64_t>();
}

int JsonView::count() const {
  const std::int64_t v = integer();
  if (v < std::numeric_limits<int>::min() || v > std::numeric_limits<int>::max())
    Fail("expected an integer of " + std::to_string(std::numeric_limits<int>::min()) + ".." +
         std::to_string(std::numeric_limits<int>::max()) + ", got " + std::to_string(v));
  return static_cast<int>(v);
}

std::string JsonView::string() const {
  if (!value_->is_string()) Fail("expected a string, got " + Describe(*value_));
  return value_->get<std::string>();
}

bool JsonView::boolean() const {
  if (!value_->is_boolean()) Fail("expected true or false, got " + Describe(*value_));
  return value_->get<bool>();
}

double JsonView::number_or(const std::string& key, double fallback) const {
  const auto v = find(key);
  return v ? v->number() : fallback;
}
std::string JsonView::string_or(const std::string& key, const std::string& fallback) const {
  const auto v = find(key);
  return v ? v->string() : fallback;
}
bool JsonView::boolean_or(const std::string& key, bool fallback) const {
  const auto v = find(key);
  return v ? v->boolean() : fallback;
}
std::int64_t JsonView::integer_or(const std::string& key, std::int64_t fallback) const {
  const auto v = find(key);
  return v ? v->integer() : fallback;
}

void ReadValue(const JsonView& v, double& out) { out = v.number(); }
void ReadValue(const JsonView& v, int& out) { out = v.count(); }
void ReadValue(const JsonView& v, bool& out) { out = v.boolean(); }
void ReadValue(const JsonView& v, std::optional<double>& out) { out = v.number(); }
void ReadValue(const JsonView& v, std::vector<double>& out) {
  for (const JsonView& x : v.elements()) out.push_back(x.number());
}

namespace {
// "Struct::a.b[2].c" -> {"a", "b", "2", "c"}
std::vector<std::string> FieldParts(std::string_view field) {
  const std::size_t colons = field.find("::");
  if (colons != std::string_view::npos) field.remove_prefix(colons + 2);
  std::vector<std::string> parts(1);
  for (const char c : field) {
    if (c == '.' || c == '[') {
      if (!parts.back().empty()) parts.emplace_back();
    } else if (c != ']') {
      parts.back() += c;
    }
  }
  if (parts.back().empty()) parts.pop_back();
  return parts;
}
}  // namespace

void ValidateAt(const JsonView& view, const std::function<void()>& validate,
                std::initializer_list<FieldPath> paths) {
  try {
    validate();
  } catch (const InputError& e) {
    if (e.field().empty()) throw;
    std::string field;  // "a/b/2/c"
    for (const std::string& part : FieldParts(e.field()))
      field += (field.empty() ? "" : "/") + part;
    std::string path = view.path();
    bool renamed = false;
    for (const FieldPath& p : paths) {
      const std::string from = p.field;
      if (field == from || field.rfind(from + "/", 0) == 0) {
        path += p.path + field.substr(from.size());
        renamed = true;
        break;
      }
    }
    if (!renamed && !field.empty()) path += "/" + field;
    throw InputError(view.file(), path.empty() ? "/" : path,
                     "expected " + e.condition() + ", got " + e.value());
  }
}

void CheckUnknownKeys(const JsonView& view, std::span<const char* const> known) {
  view.require_object();
  for (const auto& item : view.value().items()) {
    const std::string& key = item.key();  // a named variable: clang 14 cannot capture bindings
    if (std::none_of(known.begin(), known.end(), [&](const char* k) { return key == k; })) {
      std::string list;
      for (const char* k : known) list += (list.empty() ? "" : ", ") + std::string(k);
      view.at(key).Fail("unknown field (expected one of: " + list + ")");
    }
  }
}

void CheckUnknownKeys(const JsonView& view, std::initializer_list<const char*> known) {
  CheckUnknownKeys(view, std::span<const char* const>(known.begin(), known.size()));
}

void RequireSchema(const JsonView& root, const std::string& schema, int max_version) {
  root.require_object();
  const std::string id = root.string("schema");
  if (id != schema) root.at("schema").Fail("expected \"" + schema + "\", got \"" + id + "\"");
  const auto version = root.at("version").integer();
  if (version < 1 || version > max_version)
    root.at("version").Fail("unknown schema version " + std::to_string(version) +
                            " (this toolkit reads 1.." + std::to_string(max_version) + ")");
  // Every number of a piezotune document is in SI units; "units" only says so. A document
  // whose "units" claims anything else was written for another unit system: refuse it
  // rather than read its numbers as SI.
  if (const auto units = root.find("units")) {
    const std::string text = units->string();
    if (text.rfind("SI", 0) != 0)
      units->Fail("expected SI units (\"SI: ...\"): every number here is read as s, V, m; got \"" +
                  text.substr(0, 60) + "\"; convert the values to SI and write \"SI\"");
  }
}

std::string ToolkitVersion() { return PIEZOTUNE_VERSION; }

nlohmann::json NumberOrNull(double value) {
  return std::isfinite(value) ? nlohmann::json(value) : nlohmann::json(nullptr);
}

}  // namespace piezotune
