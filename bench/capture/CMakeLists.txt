artiface_add_bench(NAME capture SRCS capture_bench.cc LINK Artiface::capture Artiface::synth ${OpenCV_LIBS})
set_target_properties(bench_capture PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
target_compile_definitions(bench_capture PRIVATE ARTIFACE_BINARY_DIR="${PROJECT_BINARY_DIR}")
