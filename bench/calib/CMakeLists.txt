if(TARGET artiface_synth_calibration)
  artiface_add_bench(NAME calib SRCS calib_bench.cc
    LINK Artiface::calib Artiface::synth_calibration)
  set_target_properties(bench_calib PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
endif()
