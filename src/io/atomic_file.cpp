#include "piezotune/io/atomic_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>
#include <vector>

#include "piezotune/io/input_error.hpp"

namespace piezotune {

void WriteFileAtomically(const std::filesystem::path& path, std::string_view content) {
  const std::filesystem::path folder = path.has_parent_path() ? path.parent_path() : ".";
  std::string leaf = path.filename().string();
  leaf.insert(leaf.begin(), '.');
  leaf.append(".tmp.XXXXXX");
  const std::string pattern = (folder / leaf).string();
  std::vector<char> name(pattern.begin(), pattern.end());
  name.push_back('\0');
  const int fd = ::mkstemp(name.data());
  if (fd < 0)
    throw InputError(path.string() + ": cannot create a temporary file in '" + folder.string() +
                     "' (" + std::strerror(errno) + ")");
  const std::string temporary(name.data());
  auto fail = [&](const char* what) {
    const std::string reason = std::strerror(errno);
    ::close(fd);
    ::unlink(temporary.c_str());
    throw InputError(path.string() + ": " + what + " (" + reason + ")");
  };
  std::size_t written = 0;
  while (written < content.size()) {
    const ssize_t n = ::write(fd, content.data() + written, content.size() - written);
    if (n < 0) {
      if (errno == EINTR) continue;
      fail("write failed");
    }
    written += static_cast<std::size_t>(n);
  }
  // A replaced file keeps its mode; a new one is rw-r--r--.
  mode_t mode = 0644;
  struct stat existing {};
  if (::stat(path.c_str(), &existing) == 0 && S_ISREG(existing.st_mode)) mode = existing.st_mode & 07777;
  if (::fchmod(fd, mode) != 0) fail("cannot set permissions");
  if (::fsync(fd) != 0) fail("fsync failed");
  if (::close(fd) != 0) {
    ::unlink(temporary.c_str());
    throw InputError(path.string() + ": close failed");
  }
  if (std::rename(temporary.c_str(), path.c_str()) != 0) {
    const std::string reason = std::strerror(errno);
    ::unlink(temporary.c_str());
    throw InputError(path.string() + ": cannot rename into place (" + reason + ")");
  }
  // The rename is durable once the folder's entry is on disk too (best effort: some
  // file systems cannot fsync a folder, and the file is in place either way).
  const int folder_fd = ::open(folder.c_str(), O_RDONLY | O_DIRECTORY);
  if (folder_fd >= 0) {
    ::fsync(folder_fd);
    ::close(folder_fd);
  }
}

void CheckOutputs(const std::vector<NamedPath>& inputs, const std::vector<NamedPath>& outputs) {
  namespace fs = std::filesystem;
  auto refuse = [](const NamedPath& out, const std::string& why) {
    throw InputError(out.option + " " + out.path.string() + ": " + why);
  };
  for (std::size_t i = 0; i < outputs.size(); ++i) {
    const NamedPath& out = outputs[i];
    if (out.path.empty()) continue;
    std::error_code ec;
    const bool exists = fs::exists(out.path, ec);
    for (const NamedPath& in : inputs) {
      if (in.path.empty()) continue;
      std::error_code same_ec;
      const bool same = exists && fs::exists(in.path, same_ec) ? fs::equivalent(out.path, in.path, same_ec)
                                                               : fs::weakly_canonical(out.path, same_ec) ==
                                                                     fs::weakly_canonical(in.path, same_ec);
      if (same)
        refuse(out, "is also the input " + in.option + " " + in.path.string() +
                        "; refusing to overwrite it (choose another output file)");
    }
    for (std::size_t j = 0; j < i; ++j) {
      std::error_code same_ec;
      if (!outputs[j].path.empty() &&
          fs::weakly_canonical(out.path, same_ec) == fs::weakly_canonical(outputs[j].path, same_ec))
        refuse(out, "is also the output " + outputs[j].option);
    }
    if (exists && fs::is_directory(out.path, ec)) refuse(out, "is a folder; expected a file name");
    const fs::path folder = out.path.has_parent_path() ? out.path.parent_path() : fs::path(".");
    if (!fs::exists(folder, ec)) refuse(out, "folder '" + folder.string() + "' does not exist");
    if (!fs::is_directory(folder, ec)) refuse(out, "'" + folder.string() + "' is not a folder");
    if (::access(folder.c_str(), W_OK | X_OK) != 0)
      refuse(out, "folder '" + folder.string() + "' is not writable (" + std::strerror(errno) + ")");
    if (exists) {
      struct stat st {};
      const bool readable_stat = ::stat(out.path.c_str(), &st) == 0;
      if ((readable_stat && (st.st_mode & 0222) == 0) || ::access(out.path.c_str(), W_OK) != 0)
        refuse(out, "exists and is read-only; refusing to replace it");
    }
  }
}

std::string ReadWholeFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path.string() + ": cannot open (" + std::strerror(errno) + ")");
  std::ostringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

}  // namespace piezotune
