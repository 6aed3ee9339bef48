artiface_add_library(NAME synth
  SRCS image_effects.cc
  PUBLIC_LINK Artiface::util Artiface::calib Eigen3::Eigen ${OpenCV_LIBS})
