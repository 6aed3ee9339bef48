artiface_add_test(NAME calib/camera SRCS camera_test.cc LINK Artiface::calib)
artiface_add_test(NAME calib/io SRCS io_test.cc LINK Artiface::calib)
artiface_add_test(NAME calib/calibrate SRCS calibrate_test.cc LINK Artiface::calib)
# Tests on rendered frames need the calibration-sequence renderer (synth/calibration).
if(TARGET artiface_synth_calibration)
  artiface_add_test(NAME calib/images SRCS images_test.cc
    LINK Artiface::calib Artiface::synth_calibration)
  artiface_add_test(NAME calib/dot_model SRCS dot_model_test.cc
    LINK Artiface::calib Artiface::synth_calibration)
  artiface_add_test(NAME calib/synth_calibration_scene
    SRCS ${PROJECT_SOURCE_DIR}/tests/synth/calibration_scene_test.cc
    LINK Artiface::calib Artiface::synth_calibration)
endif()
# The command-line face (cli/cmd_calib.cc), built here until the lead wires it into cli/.
if(TARGET artiface_synth_calibration AND TARGET CLI11::CLI11)
  artiface_add_test(NAME calib/cli SRCS cli_test.cc ${PROJECT_SOURCE_DIR}/cli/cmd_calib.cc
    LINK Artiface::calib Artiface::synth_calibration CLI11::CLI11)
endif()
