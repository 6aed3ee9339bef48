artiface_add_library(NAME cli
  SRCS cmd_model.cc cmd_demo.cc cmd_synth.cc cmd_session.cc cmd_calib.cc cmd_capture.cc
       cmd_track.cc
  PUBLIC_LINK CLI11::CLI11 Artiface::util Artiface::model Artiface::formats Artiface::report
              Artiface::synth Artiface::capture Artiface::session Artiface::pipeline
              Artiface::calib Artiface::synth_calibration
              Artiface::tracking
  PRIVATE_LINK nlohmann_json::nlohmann_json)
add_executable(artiface main.cc)
target_link_libraries(artiface PRIVATE Artiface::cli)
artiface_set_warnings(artiface)
