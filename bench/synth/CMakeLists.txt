artiface_add_bench(NAME synth_render SRCS render_bench.cc LINK Artiface::synth)
set_target_properties(bench_synth_render PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
