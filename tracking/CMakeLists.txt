artiface_add_library(NAME tracking
  SRCS assignment.cc beads.cc layout.cc geometry.cc normal.cc sphere_table.cc tracker.cc track_take.cc lips.cc
       incisor_prediction.cc
  PUBLIC_LINK Artiface::util Artiface::calib Artiface::capture Artiface::model Eigen3::Eigen ${OpenCV_LIBS}
  PRIVATE_LINK nlohmann_json::nlohmann_json)
