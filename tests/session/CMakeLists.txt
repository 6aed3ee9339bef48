artiface_add_test(NAME session/store SRCS store_test.cc LINK Artiface::session)
