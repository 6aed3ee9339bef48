artiface_add_bench(NAME tracking SRCS tracking_bench.cc LINK Artiface::tracking Artiface::synth)
set_target_properties(bench_tracking PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
artiface_add_bench(NAME lips SRCS lips_bench.cc LINK Artiface::tracking Artiface::synth)
set_target_properties(bench_lips PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
