artiface_add_test(NAME pipeline/assemble SRCS assemble_test.cc LINK Artiface::pipeline)
artiface_add_test(NAME pipeline/process SRCS process_test.cc
  LINK Artiface::pipeline Artiface::session Artiface::util Artiface::synth Artiface::formats Artiface::report
       Artiface::model TIMEOUT 900)
target_compile_definitions(test_pipeline_process PRIVATE ARTIFACE_EXE="$<TARGET_FILE:artiface>")
add_dependencies(test_pipeline_process artiface)
# The 34-item session from video, end to end (about a minute on two cores).
artiface_add_test(NAME pipeline/identity SRCS identity_test.cc
  LINK Artiface::pipeline Artiface::session Artiface::synth TIMEOUT 900)
