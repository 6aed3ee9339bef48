artiface_add_library(NAME report
  SRCS tables.cc plots.cc
  PUBLIC_LINK Artiface::util Artiface::model Artiface::formats
  PRIVATE_LINK nlohmann_json::nlohmann_json opencv_core opencv_imgproc opencv_imgcodecs)
