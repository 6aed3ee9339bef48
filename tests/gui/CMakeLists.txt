find_package(Qt6 6.4 REQUIRED COMPONENTS Test)
set(CMAKE_AUTOMOC ON)
find_program(ARTIFACE_XVFB_RUN xvfb-run)

# artiface_gui_test(<name> <source> <libs...>): a QtTest binary run offscreen and under Xvfb
# (the xcb platform) when xvfb-run is there. The Label page (the one that draws the most)
# runs once more at QT_SCALE_FACTOR=2 (high DPI).
# Each run has its own settings folder (XDG_CONFIG_HOME), so the window's remembered state
# never leaks between runs or into the user's.
function(artiface_gui_test name source)
  add_executable(test_gui_${name} ${source})
  target_link_libraries(test_gui_${name} PRIVATE Artiface::gui Qt6::Test ${ARGN})
  target_compile_definitions(test_gui_${name} PRIVATE ARTIFACE_BINARY_DIR="${PROJECT_BINARY_DIR}")
  artiface_set_warnings(test_gui_${name})
  set(cfg ${PROJECT_BINARY_DIR}/test-scratch/config)
  add_test(NAME gui/${name} COMMAND test_gui_${name})
  set_tests_properties(gui/${name} PROPERTIES TIMEOUT 300
    ENVIRONMENT "QT_QPA_PLATFORM=offscreen;XDG_CONFIG_HOME=${cfg}-${name}")
  if(name STREQUAL "label_page")
    add_test(NAME gui/${name}_2x COMMAND test_gui_${name})
    set_tests_properties(gui/${name}_2x PROPERTIES TIMEOUT 300
      ENVIRONMENT "QT_QPA_PLATFORM=offscreen;QT_SCALE_FACTOR=2;XDG_CONFIG_HOME=${cfg}-${name}-2x")
  endif()
  if(ARTIFACE_XVFB_RUN)
    add_test(NAME gui/${name}_xvfb COMMAND ${ARTIFACE_XVFB_RUN} -a $<TARGET_FILE:test_gui_${name}> -platform xcb)
    set_tests_properties(gui/${name}_xvfb PROPERTIES TIMEOUT 300
      ENVIRONMENT "XDG_CONFIG_HOME=${cfg}-${name}-xvfb;ARTIFACE_SHOT_SUFFIX=-xvfb")
  endif()
endfunction()

artiface_gui_test(model_page model_page_test.cc Artiface::model Artiface::formats)
artiface_gui_test(label_page label_page_test.cc Artiface::synth Artiface::session Artiface::pipeline)
artiface_gui_test(calibrate_page calibrate_page_test.cc Artiface::synth_calibration Artiface::session)
artiface_gui_test(record_page record_page_test.cc Artiface::session Artiface::capture Artiface::synth)
if(ARTIFACE_WITH_ARAVIS)
  # Aravis's fake GigE camera on a private loopback (the test enters a network namespace
  # before Qt starts; it skips, saying why, where that is not permitted).
  artiface_gui_test(record_camera record_camera_test.cc Artiface::session Artiface::capture
    Artiface::synth)
endif()
artiface_gui_test(label_initial label_initial_test.cc Artiface::synth Artiface::session Artiface::pipeline)
