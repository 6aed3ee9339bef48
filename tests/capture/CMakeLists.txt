artiface_add_test(NAME capture/recording SRCS recording_test.cc LINK Artiface::capture)
artiface_add_test(NAME capture/video_file SRCS video_file_test.cc LINK Artiface::capture ${OpenCV_LIBS})
artiface_add_test(NAME capture/async_recorder SRCS async_recorder_test.cc LINK Artiface::capture)
