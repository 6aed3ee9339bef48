// Content hashes of files: 64-bit XXH3 (xxHash), streamed, as 16 hex digits. Used to tell
// whether a take's video changed since it was recorded; not a cryptographic hash.
#pragma once

#include <filesystem>
#include <string>

namespace artiface {

/// Hashes a whole file. Throws InputError naming the file if it cannot be read.
std::string FileContentHash(const std::filesystem::path& path);

}  // namespace artiface
