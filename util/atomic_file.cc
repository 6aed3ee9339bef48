#include "util/atomic_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <random>
#include <sstream>

#include "util/error.h"

namespace artiface {
namespace {

std::string Errno() { return std::strerror(errno); }

}  // namespace

AtomicFile::AtomicFile(std::filesystem::path path) : path_(std::move(path)) {
  std::random_device rd;
  std::filesystem::path dir = path_.parent_path();
  if (dir.empty()) dir = ".";
  if (!std::filesystem::is_directory(dir)) {
    throw InputError(path_.string() + ": folder " + dir.string() + " does not exist");
  }
  tmp_ = dir / ("." + path_.filename().string() + ".tmp" + std::to_string(rd() % 1000000));
  fd_ = ::open(tmp_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd_ < 0) throw InputError(path_.string() + ": cannot create: " + Errno());
}

AtomicFile::~AtomicFile() {
  if (fd_ >= 0) ::close(fd_);
  if (!committed_) ::unlink(tmp_.c_str());
}

void AtomicFile::Write(std::string_view bytes) {
  ARTIFACE_CHECK(!committed_);
  const char* p = bytes.data();
  size_t left = bytes.size();
  while (left > 0) {
    ssize_t n = ::write(fd_, p, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw InputError(path_.string() + ": write failed: " + Errno());
    }
    p += n;
    left -= static_cast<size_t>(n);
  }
}

void AtomicFile::Commit() {
  ARTIFACE_CHECK(!committed_);
  if (::fsync(fd_) != 0) throw InputError(path_.string() + ": sync failed: " + Errno());
  if (::close(fd_) != 0) {
    fd_ = -1;
    throw InputError(path_.string() + ": close failed: " + Errno());
  }
  fd_ = -1;
  if (::rename(tmp_.c_str(), path_.c_str()) != 0) {
    throw InputError(path_.string() + ": cannot rename into place: " + Errno());
  }
  committed_ = true;
}

void WriteFileAtomically(const std::filesystem::path& path, std::string_view content) {
  AtomicFile f(path);
  f.Write(content);
  f.Commit();
}

std::string ReadFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path.string() + ": cannot open: " + Errno());
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw InputError(path.string() + ": read failed");
  return ss.str();
}

}  // namespace artiface
