#pragma once
// model.json (docs/design.md, "Files"): plant parameters in SI units, their covariance and
// fit report, and the source files with their checksums.
//
//   {"schema": "piezotune.model", "version": 1,
//    "parameters": {"a": s^2, "b": s, "dp": m/V, "A": m/V, "B": 1/V, "C": 1/V, "U": V,
//                   "creep": [{"tau": s, "k": m/V}, ...]},
//    "covariance": {"parameters": ["a", ...], "matrix": [[...], ...]},   (optional)
//    "fit_report": {...},                                                 (optional)
//    "sources": [{"file": "...", "sha256": "...",
//                 "columns": {"time": {"name": "t_s", "unit": "s"}, "input": ..., "output": ...},
//                 "intersample": "zoh" | "foh"}],                          (records)
//    "input_delay": {"samples": 1, "sample_time": s, "seconds": s},      (optional)
//    "warnings": ["..."],                                                 (optional)
//    "description": "..."}
//
// "input_delay" is the delay identify found between the input and the output record, a
// property of the rig (amplifier, sensor, acquisition) that tune takes as its default
// measurement delay. "warnings" are what identify found implausible or did not identify;
// every command that reads the model repeats them.

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "piezotune/model/plant_parameters.hpp"

namespace piezotune {

inline constexpr const char* kModelSchema = "piezotune.model";
inline constexpr int kModelSchemaVersion = 1;

struct ParameterCovariance {
  std::vector<std::string> names;           // parameter names, as in "parameters"
  std::vector<std::vector<double>> matrix;  // SI units squared, symmetric
  bool empty() const { return names.empty(); }
};

struct SourceColumn {
  std::string role;  // "time", "input", "output"
  std::string name;  // as in the header
  std::string unit;  // as used: "s", "V", "um", ...
};

struct SourceFile {
  std::string file;
  std::string sha256;
  std::vector<SourceColumn> columns;  // for a record; empty for a model
  std::string intersample;            // for a record: "zoh" | "foh"; empty for a model
};

struct InputDelay {
  int samples = 0;
  double sample_time = 0.0;  // of the records it was found on [s]
  double seconds() const { return samples * sample_time; }
  // The delay in samples of another sample time `ts`, to the nearest: what tune runs and the
  // state-space exports carry.
  double samples_at(double ts) const { return std::round(seconds() / ts); }
};

struct ModelFile {
  PlantParameters parameters;
  ParameterCovariance covariance;
  nlohmann::json fit_report;  // null when absent
  std::vector<SourceFile> sources;
  std::optional<InputDelay> input_delay;  // absent: not identified
  std::vector<std::string> warnings;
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
