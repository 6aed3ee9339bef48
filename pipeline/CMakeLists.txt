artiface_add_library(NAME pipeline
  SRCS representative.cc assemble.cc
  PUBLIC_LINK Artiface::util Artiface::model Artiface::session
  PRIVATE_LINK nlohmann_json::nlohmann_json)
