artiface_add_test(NAME capture/recording SRCS recording_test.cc LINK Artiface::capture)
