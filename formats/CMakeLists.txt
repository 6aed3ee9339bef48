artiface_add_library(NAME formats
  SRCS csv.cc table_io.cc recipe_io.cc model_io.cc model_inputs.cc
  PUBLIC_LINK Artiface::util Artiface::model
  PRIVATE_LINK nlohmann_json::nlohmann_json)
