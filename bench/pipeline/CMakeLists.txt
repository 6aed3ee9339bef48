artiface_add_bench(NAME pipeline SRCS pipeline_bench.cc LINK Artiface::pipeline Artiface::capture Artiface::session)
set_target_properties(bench_pipeline PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
