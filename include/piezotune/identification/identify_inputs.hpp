#pragma once
// What `piezotune identify` and piezotune.identify() both do around Identify: the
// options from the text they are given, each record's inter-sample behaviour, the
// sources model.json lists, its description and whether there is a model to write.
// Messages name the fields ("IdentifySettings::structure 'full': expected ..."); a front
// end names its own option for a field.
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "piezotune/identification/grey_box.hpp"
#include "piezotune/io/csv.hpp"
#include "piezotune/io/model_file.hpp"

namespace piezotune::identification {

// The options of one identify call as text and counts.
struct IdentifySettings {
  std::string structure = "joint";  // armax | dynamics | hysteresis | joint
  std::string armax = "2,2,2,1";    // ARMAX orders na,nb,nc,nk (structure armax)
  std::vector<std::string> fixed;   // parameters held at their initial values
  int creep = 0;                    // creep elements to fit without an initial model
  int max_delay = 0;                // input delays 0..max_delay are tried [samples]
  int threads = 0;                  // 0: all hardware threads
};

// Parses the structure and the ARMAX orders (InputError naming the field); the rest is
// checked by IdentificationOptions::Validate when Identify runs. The initial model, when
// there is one, is the caller's to set.
IdentificationOptions ToIdentificationOptions(const IdentifySettings& settings);

// The records of one identify call and the checksum model.json records for each: of its
// file, or of its samples when it came from memory.
struct IdentifyRecords {
  std::vector<Record> fit, held_out;
  std::vector<std::string> checksums;  // one per record: fit, then held out
};

// Sets every record's inter-sample behaviour from `intersample` (ApplyIntersample: one
// value for all, or one per record, fit then held out; none: each keeps its own; errors
// name IdentifyRecords::intersample) and returns the sources model.json lists: the
// initial model when there is one, then every record with its columns, units and
// inter-sample behaviour.
std::vector<SourceFile> IdentifySources(IdentifyRecords& records,
                                        const std::vector<std::string>& intersample,
                                        const std::optional<SourceFile>& initial);

// "identified by <by> from <each fitting record's file>", model.json's description.
std::string IdentifiedDescription(std::string_view by, std::span<const Record> fit);

// False for an ARMAX fit without a continuous-time plant: there is no model to write.
bool HasModel(const IdentificationResult& result);

}  // namespace piezotune::identification
