artiface_add_library(NAME calib
  SRCS camera.cc
  PUBLIC_LINK Artiface::util Eigen3::Eigen ${OpenCV_LIBS})
