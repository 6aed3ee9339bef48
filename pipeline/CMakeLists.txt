artiface_add_library(NAME pipeline
  SRCS representative.cc assemble.cc track_take_adapter.cc process.cc export.cc synthetic_session.cc
       station.cc labelling.cc
  PUBLIC_LINK Artiface::util Artiface::model Artiface::session
  PRIVATE_LINK Artiface::formats Artiface::calib Artiface::capture Artiface::tracking Artiface::report
               Artiface::synth Artiface::synth_calibration
               nlohmann_json::nlohmann_json Threads::Threads)
