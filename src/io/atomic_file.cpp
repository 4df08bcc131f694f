#include "piezotune/io/atomic_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "piezotune/error.hpp"
#include "piezotune/sim/cluster.hpp"

namespace piezotune {

AtomicFile::AtomicFile(std::filesystem::path path) : path_(std::move(path)) {
  // On an MPI job's other ranks nothing is written: rank 0 writes every output once.
  if (!cluster::IsOutputRank()) {
    discard_ = true;
    return;
  }
  const std::filesystem::path folder = path_.has_parent_path() ? path_.parent_path() : ".";
  std::string leaf = path_.filename().string();
  leaf.insert(leaf.begin(), '.');
  leaf.append(".tmp.XXXXXX");
  const std::string pattern = (folder / leaf).string();
  std::vector<char> name(pattern.begin(), pattern.end());
  name.push_back('\0');
  fd_ = ::mkstemp(name.data());
  if (fd_ < 0)
    throw InputError(path_.string() + ": cannot create a temporary file in '" + folder.string() +
                     "' (" + std::strerror(errno) + ")");
  temporary_ = name.data();
}

AtomicFile::~AtomicFile() {
  if (discard_) return;
  if (fd_ >= 0) ::close(fd_);
  if (!committed_) ::unlink(temporary_.c_str());
}

void AtomicFile::Fail(const char* what) {
  const std::string reason = std::strerror(errno);
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  ::unlink(temporary_.c_str());
  committed_ = true;  // nothing left to remove
  throw InputError(path_.string() + ": " + what + " (" + reason + ")");
}

void AtomicFile::Write(std::string_view content) {
  if (discard_) return;
  if (fd_ < 0) throw std::logic_error("AtomicFile::Write after Commit");
  std::size_t written = 0;
  while (written < content.size()) {
    const ssize_t n = ::write(fd_, content.data() + written, content.size() - written);
    if (n < 0) {
      if (errno == EINTR) continue;
      Fail("write failed");
    }
    written += static_cast<std::size_t>(n);
  }
}

void AtomicFile::Commit() {
  if (discard_) return;
  if (fd_ < 0) throw std::logic_error("AtomicFile::Commit twice");
  // A replaced file keeps its mode; a new one is rw-r--r--.
  mode_t mode = 0644;
  struct stat existing {};
  if (::stat(path_.c_str(), &existing) == 0 && S_ISREG(existing.st_mode))
    mode = existing.st_mode & 07777;
  if (::fchmod(fd_, mode) != 0) Fail("cannot set permissions");
  if (::fsync(fd_) != 0) Fail("fsync failed");
  const int fd = fd_;
  fd_ = -1;
  if (::close(fd) != 0) {
    ::unlink(temporary_.c_str());
    committed_ = true;
    throw InputError(path_.string() + ": close failed");
  }
  if (std::rename(temporary_.c_str(), path_.c_str()) != 0) {
    const std::string reason = std::strerror(errno);
    ::unlink(temporary_.c_str());
    committed_ = true;
    throw InputError(path_.string() + ": cannot rename into place (" + reason + ")");
  }
  committed_ = true;
  // The rename is durable once the folder's entry is on disk too (best effort: some
  // file systems cannot fsync a folder, and the file is in place either way).
  const std::filesystem::path folder = path_.has_parent_path() ? path_.parent_path() : ".";
  const int folder_fd = ::open(folder.c_str(), O_RDONLY | O_DIRECTORY);
  if (folder_fd >= 0) {
    ::fsync(folder_fd);
    ::close(folder_fd);
  }
}

void WriteFileAtomically(const std::filesystem::path& path, std::string_view content) {
  AtomicFile file(path);
  file.Write(content);
  file.Commit();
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
      const bool same =
          exists && fs::exists(in.path, same_ec)
              ? fs::equivalent(out.path, in.path, same_ec)
              : fs::weakly_canonical(out.path, same_ec) == fs::weakly_canonical(in.path, same_ec);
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
      refuse(out,
             "folder '" + folder.string() + "' is not writable (" + std::strerror(errno) + ")");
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
