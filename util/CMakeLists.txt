find_package(PkgConfig REQUIRED)
pkg_check_modules(XXHASH REQUIRED IMPORTED_TARGET libxxhash)
artiface_add_library(NAME util SRCS error.cc atomic_file.cc file_hash.cc
  PRIVATE_LINK PkgConfig::XXHASH)
