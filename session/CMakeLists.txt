artiface_add_library(NAME session
  SRCS sqlite.cc store.cc
  PUBLIC_LINK Artiface::util
  PRIVATE_LINK SQLite::SQLite3)
