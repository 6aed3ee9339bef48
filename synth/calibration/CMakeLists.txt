# The synthetic calibration sequence (issue 4): renders the calibration object in both
# views. Uses synth's sensor effects (noise) and calib's camera model.
artiface_add_library(NAME synth_calibration
  SRCS calibration_scene.cc
  PUBLIC_LINK Artiface::calib Artiface::util ${OpenCV_LIBS}
  PRIVATE_LINK Artiface::synth nlohmann_json::nlohmann_json)
