#include "piezotune/identification/identify_inputs.hpp"

namespace piezotune::identification {

IdentificationOptions ToIdentificationOptions(const IdentifySettings& settings) {
  IdentificationOptions options;
  options.structure = ParseStructure(settings.structure, "IdentifySettings::structure");
  options.armax = ParseArmaxOrders(settings.armax, "IdentifySettings::armax");
  options.fixed = settings.fixed;
  options.num_creep = settings.creep;
  options.max_delay = settings.max_delay;
  options.threads = settings.threads;
  return options;
}

std::vector<SourceFile> IdentifySources(IdentifyRecords& records,
                                        const std::vector<std::string>& intersample,
                                        const std::optional<SourceFile>& initial) {
  std::vector<Record*> all;
  for (auto* set : {&records.fit, &records.held_out})
    for (Record& r : *set) all.push_back(&r);
  ApplyIntersample(intersample, all, "IdentifyRecords::intersample");
  std::vector<SourceFile> sources;
  if (initial) sources.push_back(*initial);
  for (std::size_t i = 0; i < all.size(); ++i) {
    const Record& r = *all[i];
    sources.push_back({r.file,
                       records.checksums.at(i),
                       {{"time", r.time_column, r.time_unit},
                        {"input", r.input_column, r.input_unit},
                        {"output", r.output_column, r.output_unit}},
                       IntersampleName(r.intersample)});
  }
  return sources;
}

std::string IdentifiedDescription(std::string_view by, std::span<const Record> fit) {
  std::string description = "identified by " + std::string(by) + " from";
  for (const Record& r : fit) description += " " + r.file;
  return description;
}

bool HasModel(const IdentificationResult& result) {
  return !(result.structure == Structure::kArmax && result.armax &&
           !result.armax->continuous.valid);
}

}  // namespace piezotune::identification
