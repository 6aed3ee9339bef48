artiface_add_test(NAME pipeline/assemble SRCS assemble_test.cc LINK Artiface::pipeline)
