artiface_add_library(NAME synth
  SRCS image_effects.cc head_model.cc articulation.cc scene.cc ground_truth.cc live_source.cc session_writer.cc
  PUBLIC_LINK Artiface::util Artiface::calib Artiface::capture Eigen3::Eigen ${OpenCV_LIBS}
  PRIVATE_LINK nlohmann_json::nlohmann_json)
