artiface_add_test(NAME calib/camera SRCS camera_test.cc LINK Artiface::calib)
artiface_add_test(NAME calib/io SRCS io_test.cc LINK Artiface::calib)
artiface_add_test(NAME calib/calibrate SRCS calibrate_test.cc LINK Artiface::calib)
