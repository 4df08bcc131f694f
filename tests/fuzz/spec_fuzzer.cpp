// Fuzzes the spec.json reader: any bytes either give a spec that survives a write/read
// round trip in memory, or InputError. Nothing else.
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "piezotune/error.hpp"
#include "piezotune/tuning/spec_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const nlohmann::json doc = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (doc.is_discarded()) return 0;
  piezotune::TuningSpec spec;
  try {
    spec = piezotune::SpecFromJson(doc, "fuzz.json");
  } catch (const piezotune::InputError&) {
    return 0;
  }
  const nlohmann::json written = piezotune::SpecToJson(spec);
  const nlohmann::json again =
      piezotune::SpecToJson(piezotune::SpecFromJson(written, "round-trip"));
  if (written != again) std::abort();
  return 0;
}
