#pragma once
// SHA-256 (FIPS 180-4), used to record the checksums of source files and models.

#include <filesystem>
#include <string>
#include <string_view>

namespace piezotune {

std::string Sha256Hex(std::string_view data);
std::string Sha256OfFile(const std::filesystem::path& path);  // throws InputError

}  // namespace piezotune
