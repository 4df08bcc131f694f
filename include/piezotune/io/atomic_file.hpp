#pragma once
// Atomic writes: the content goes to a temporary file in the target's folder, is
// flushed to disk, and is renamed over the target. An interrupted or failed run never
// leaves a half-written file, and never touches what was there before; a process killed
// between creating and renaming the temporary can leave a hidden ".NAME.tmp.XXXXXX"
// beside the target, which is never read. In an MPI job (sim/cluster.hpp) only rank 0
// writes; on the other ranks an AtomicFile writes nothing.

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace piezotune {

// A file written in parts and put in place at the end: the parts go to the temporary,
// Commit() renames it over the target. Destroyed without Commit (an error, an
// interruption unwinding the stack) it removes the temporary and leaves the target as it
// was. Throws InputError naming the path.
class AtomicFile {
 public:
  explicit AtomicFile(std::filesystem::path path);
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;
  void Write(std::string_view content);
  void Commit();
  const std::filesystem::path& path() const { return path_; }

 private:
  [[noreturn]] void Fail(const char* what);
  std::filesystem::path path_;
  std::string temporary_;
  int fd_ = -1;
  bool committed_ = false;
  bool discard_ = false;  // not the output rank
};

// The whole content at once, through AtomicFile.
// Throws InputError naming the path if the folder is not writable. A file that is
// replaced keeps its permission bits; a new one gets 0644.
void WriteFileAtomically(const std::filesystem::path& path, std::string_view content);

// A file a command reads or writes, with the option that named it (for messages).
struct NamedPath {
  std::string option;  // e.g. "--out"
  std::filesystem::path path;
};

// Checks a command's outputs before any work, so that a run never fails at its end for
// a reason it could have seen at its start, and never destroys what the user had.
// Throws InputError "<option> <path>: <why>" for an output that
//  - is one of the inputs (the same file, also through a symlink or a hard link),
//  - is a folder, or lies in a folder that does not exist or is not writable,
//  - exists and is read-only (no write permission bit, or not writable by this user):
//    it is refused, never replaced.
// Empty output paths (an optional output not asked for) are skipped.
void CheckOutputs(const std::vector<NamedPath>& inputs, const std::vector<NamedPath>& outputs);

// Reads a whole file; throws InputError "<path>: cannot open (...)".
std::string ReadWholeFile(const std::filesystem::path& path);

}  // namespace piezotune
