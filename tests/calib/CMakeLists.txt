artiface_add_test(NAME calib/camera SRCS camera_test.cc LINK Artiface::calib)
