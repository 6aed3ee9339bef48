# Helpers for Artiface's targets: one call per library, test or benchmark, so that a
# module's dependencies read at a glance.

set(ARTIFACE_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor -Wold-style-cast
    -Wcast-align -Woverloaded-virtual -Wimplicit-fallthrough
    # GCC 12 reports false -Wrestrict positives inside libstdc++ string concatenation.
    -Wno-restrict)

function(artiface_set_warnings target)
  target_compile_options(${target} PRIVATE ${ARTIFACE_WARNINGS})
  if(ARTIFACE_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()

# artiface_add_library(NAME name SRCS ... [PUBLIC_LINK ...] [PRIVATE_LINK ...])
# Creates artiface_<name> and the alias Artiface::<name>. Headers are included by path from
# the project root: #include "model/guided_pca.h".
function(artiface_add_library)
  cmake_parse_arguments(A "" "NAME" "SRCS;PUBLIC_LINK;PRIVATE_LINK" ${ARGN})
  set(target artiface_${A_NAME})
  add_library(${target} STATIC ${A_SRCS})
  add_library(Artiface::${A_NAME} ALIAS ${target})
  target_include_directories(${target} PUBLIC ${PROJECT_SOURCE_DIR})
  target_compile_features(${target} PUBLIC cxx_std_20)
  target_link_libraries(${target} PUBLIC ${A_PUBLIC_LINK} PRIVATE ${A_PRIVATE_LINK})
  artiface_set_warnings(${target})
endfunction()

# artiface_add_test(NAME module/what SRCS ... [LINK ...] [LABELS ...] [TIMEOUT s])
# One GoogleTest executable; its tests are registered as module/what.Suite.Case so that
# `ctest -R model/` selects a module.
function(artiface_add_test)
  cmake_parse_arguments(A "" "NAME;TIMEOUT" "SRCS;LINK;LABELS" ${ARGN})
  string(REPLACE "/" "_" exe "test_${A_NAME}")
  add_executable(${exe} ${A_SRCS})
  target_link_libraries(${exe} PRIVATE ${A_LINK} GTest::gtest GTest::gmock GTest::gtest_main)
  target_compile_definitions(${exe} PRIVATE
      ARTIFACE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
      ARTIFACE_BINARY_DIR="${PROJECT_BINARY_DIR}")
  artiface_set_warnings(${exe})
  if(NOT A_TIMEOUT)
    set(A_TIMEOUT 600)
  endif()
  gtest_discover_tests(${exe} TEST_PREFIX "${A_NAME}." DISCOVERY_TIMEOUT 60
      PROPERTIES TIMEOUT ${A_TIMEOUT} LABELS "${A_LABELS}")
endfunction()

# artiface_add_bench(NAME name SRCS ... [LINK ...])
function(artiface_add_bench)
  cmake_parse_arguments(A "" "NAME" "SRCS;LINK" ${ARGN})
  set(exe bench_${A_NAME})
  add_executable(${exe} ${A_SRCS})
  target_link_libraries(${exe} PRIVATE ${A_LINK} benchmark::benchmark)
  artiface_set_warnings(${exe})
  set_property(GLOBAL APPEND PROPERTY ARTIFACE_BENCHES ${exe})
endfunction()
