#pragma once
// model.json (docs/design.md section 10): plant parameters in SI units, their covariance and
// fit report, and the source files with their checksums.
//
//   {"schema": "piezotune.model", "version": 1,
//    "parameters": {"a": s^2, "b": s, "dp": m/V, "A": m/V, "B": 1/V, "C": 1/V, "U": V,
//                   "creep": [{"tau": s, "k": m/V}, ...]},
//    "covariance": {"parameters": ["a", ...], "matrix": [[...], ...]},   (optional)
//    "fit_report": {...},                                                 (optional)
//    "sources": [{"file": "...", "sha256": "..."}], "description": "..."}

#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "piezotune/model/plant_parameters.hpp"

namespace piezotune {

inline constexpr const char* kModelSchema = "piezotune.model";
inline constexpr int kModelSchemaVersion = 1;

struct ParameterCovariance {
  std::vector<std::string> names;           // parameter names, as in "parameters"
  std::vector<std::vector<double>> matrix;  // SI units squared, symmetric
  bool empty() const { return names.empty(); }
};

struct SourceFile {
  std::string file;
  std::string sha256;
};

struct ModelFile {
  PlantParameters parameters;
  ParameterCovariance covariance;
  nlohmann::json fit_report;  // null when absent
  std::vector<SourceFile> sources;
  std::string description;
};

// Reads and validates; throws InputError "<file>: /parameters/B: ..." on bad input.
ModelFile ReadModelFile(const std::filesystem::path& path);
// The same from a parsed document; `file` names it in messages.
ModelFile ModelFromJson(const nlohmann::json& doc, const std::string& file);
nlohmann::json ModelToJson(const ModelFile& model);
// Validates (refusing non-finite numbers) and writes atomically.
void WriteModelFile(const std::filesystem::path& path, const ModelFile& model);

}  // namespace piezotune
