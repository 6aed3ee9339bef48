artiface_add_test(NAME model/planted SRCS planted_test.cc LINK Artiface::model)
artiface_add_test(NAME model/invariance SRCS invariance_test.cc LINK Artiface::model Artiface::formats)
artiface_add_test(NAME model/consistency SRCS consistency_test.cc LINK Artiface::model Artiface::formats)
artiface_add_test(NAME model/errors SRCS errors_test.cc LINK Artiface::model Artiface::formats)
