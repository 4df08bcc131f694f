// Fuzzes the model.json reader: any bytes either give a model that validates and
// survives a write/read round trip in memory, or InputError. Nothing else.
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "piezotune/error.hpp"
#include "piezotune/io/model_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const nlohmann::json doc = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (doc.is_discarded()) return 0;
  piezotune::ModelFile model;
  try {
    model = piezotune::ModelFromJson(doc, "fuzz.json");
  } catch (const piezotune::InputError&) {
    return 0;
  }
  model.parameters.Validate();  // must not throw once read
  const auto back = piezotune::ModelFromJson(piezotune::ModelToJson(model), "round-trip");
  if (back.parameters.a != model.parameters.a || back.parameters.C != model.parameters.C)
    std::abort();
  return 0;
}
