// Fuzzes the gains.json reader: any bytes either give a table whose gains validate and
// which round-trips through the writer's JSON, or InputError. Nothing else.
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "piezotune/error.hpp"
#include "piezotune/io/gain_table.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const nlohmann::json doc = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (doc.is_discarded()) return 0;
  piezotune::GainTable table;
  try {
    table = piezotune::GainTableFromJson(doc, "fuzz.json");
    for (const auto& c : table.columns) (void)table.column(c.name);
  } catch (const piezotune::InputError&) {
    return 0;
  }
  for (const auto& c : table.columns) c.gains.Validate();  // must not throw once read
  table.variant.Validate();
  const auto back = piezotune::GainTableFromJson(piezotune::GainTableToJson(table), "round-trip");
  if (back.columns.size() != table.columns.size()) std::abort();
  return 0;
}
