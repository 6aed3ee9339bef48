artiface_add_library(NAME tracking
  SRCS beads.cc layout.cc geometry.cc tracker.cc lips.cc
  PUBLIC_LINK Artiface::util Artiface::calib Artiface::capture Artiface::model Eigen3::Eigen ${OpenCV_LIBS}
  PRIVATE_LINK nlohmann_json::nlohmann_json)
