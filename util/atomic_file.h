// Writing an output file so that it is either complete or absent: the content goes to a
// temporary file in the same folder, is flushed to disk, then renamed over the target.
// A crash, a full disk or an exception before Commit() leaves no partial file behind.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>

namespace artiface {

class AtomicFile {
 public:
  /// Opens a temporary file beside `path`. Throws InputError if the folder is not writable.
  explicit AtomicFile(std::filesystem::path path);
  /// Removes the temporary file unless Commit() succeeded.
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  /// Appends bytes. Throws InputError (naming the file) on a write error such as a full disk.
  void Write(std::string_view bytes);
  /// Flushes, syncs and renames into place. Throws InputError on failure.
  void Commit();

  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
  std::filesystem::path tmp_;
  int fd_ = -1;
  bool committed_ = false;
};

/// Writes `content` to `path` atomically (see AtomicFile).
void WriteFileAtomically(const std::filesystem::path& path, std::string_view content);

/// Reads a whole file. Throws InputError naming the file if it cannot be read.
std::string ReadFile(const std::filesystem::path& path);

}  // namespace artiface
