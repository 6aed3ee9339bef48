artiface_add_bench(NAME gui SRCS scrub_bench.cc LINK Artiface::gui Artiface::synth Artiface::session Artiface::pipeline)
set_target_properties(bench_gui PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
