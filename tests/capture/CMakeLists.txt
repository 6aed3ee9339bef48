artiface_add_test(NAME capture/recording SRCS recording_test.cc LINK Artiface::capture)
artiface_add_test(NAME capture/video_file SRCS video_file_test.cc LINK Artiface::capture ${OpenCV_LIBS})
artiface_add_test(NAME capture/async_recorder SRCS async_recorder_test.cc LINK Artiface::capture)
artiface_add_test(NAME capture/frame_prefetcher SRCS frame_prefetcher_test.cc LINK Artiface::capture)
artiface_add_test(NAME capture/pixel_convert SRCS pixel_convert_test.cc LINK Artiface::capture ${OpenCV_LIBS})
if(ARTIFACE_WITH_ARAVIS)
  # Each case runs in its own network namespace (a private loopback for the fake camera).
  artiface_add_test(NAME capture/gige SRCS gige_test.cc LINK Artiface::capture Artiface::synth TIMEOUT 120)
endif()
if(ARTIFACE_WITH_V4L2)
  # Skips on a host without vivid; runs inside the VM of capture/vm.
  artiface_add_test(NAME capture/vivid SRCS vivid_test.cc LINK Artiface::capture)
endif()
if(ARTIFACE_WITH_LIBCAMERA)
  artiface_add_test(NAME capture/vimc SRCS vimc_test.cc LINK Artiface::capture)
endif()
if(ARTIFACE_WITH_V4L2 AND ARTIFACE_WITH_LIBCAMERA)
  # vivid and vimc in a QEMU VM (about a minute; exit 77 = skipped, the output says why).
  add_test(NAME capture/vm COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/vm/run-capture-vm.sh ${PROJECT_BINARY_DIR})
  set_tests_properties(capture/vm PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 1200 RUN_SERIAL TRUE
                       LABELS vm)
endif()
