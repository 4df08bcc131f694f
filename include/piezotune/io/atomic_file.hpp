#pragma once
// Atomic writes: the content goes to a temporary file in the target's folder, is
// flushed to disk, and is renamed over the target. An interrupted or failed run never
// leaves a half-written file, and never touches what was there before; a process killed
// between creating and renaming the temporary can leave a hidden ".NAME.tmp.XXXXXX"
// beside the target, which is never read.

#include <filesystem>
#include <string>
#include <string_view>

namespace piezotune {

// Throws InputError naming the path if the folder is not writable.
void WriteFileAtomically(const std::filesystem::path& path, std::string_view content);

// Reads a whole file; throws InputError "<path>: cannot open (...)".
std::string ReadWholeFile(const std::filesystem::path& path);

}  // namespace piezotune
