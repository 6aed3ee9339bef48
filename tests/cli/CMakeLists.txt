artiface_add_test(NAME cli/model SRCS model_cli_test.cc LINK Artiface::formats)
target_compile_definitions(test_cli_model PRIVATE ARTIFACE_EXE="$<TARGET_FILE:artiface>")
add_dependencies(test_cli_model artiface)
