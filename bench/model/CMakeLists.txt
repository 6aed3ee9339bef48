artiface_add_bench(NAME model SRCS model_bench.cc LINK Artiface::model Artiface::formats)
set_target_properties(bench_model PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
