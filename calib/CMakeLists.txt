artiface_add_library(NAME calib
  SRCS camera.cc json_fields.cc rig_io.cc calib_object.cc view_camera.cc dlt.cc calibrate.cc
       triangulate.cc detect.cc calib_io.cc report.cc calibrate_job.cc dot_model.cc
  PUBLIC_LINK Artiface::util Eigen3::Eigen ${OpenCV_LIBS}
  PRIVATE_LINK nlohmann_json::nlohmann_json)
