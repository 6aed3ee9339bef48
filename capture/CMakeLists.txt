pkg_check_modules(FFMPEG REQUIRED IMPORTED_TARGET libavformat libavcodec libavutil libswscale)
set(capture_srcs frame_source.cc lossless_codec.cc recording.cc async_recorder.cc
    video_file_source.cc image_sequence_source.cc pixel_convert.cc devices.cc capture_loop.cc
    frame_prefetcher.cc)
set(capture_private PkgConfig::FFMPEG)
set(capture_defs)
if(ARTIFACE_WITH_ARAVIS)
  pkg_check_modules(ARAVIS REQUIRED IMPORTED_TARGET aravis-0.8)
  list(APPEND capture_srcs gige_source.cc)
  list(APPEND capture_defs ARTIFACE_HAVE_ARAVIS)
endif()
if(ARTIFACE_WITH_V4L2)
  list(APPEND capture_srcs v4l2_source.cc)
  list(APPEND capture_defs ARTIFACE_HAVE_V4L2)
endif()
if(ARTIFACE_WITH_LIBCAMERA)
  pkg_check_modules(LIBCAMERA REQUIRED IMPORTED_TARGET libcamera)
  list(APPEND capture_srcs libcamera_source.cc)
  list(APPEND capture_private PkgConfig::LIBCAMERA)
  list(APPEND capture_defs ARTIFACE_HAVE_LIBCAMERA)
endif()
artiface_add_library(NAME capture
  SRCS ${capture_srcs}
  PUBLIC_LINK Artiface::util opencv_core opencv_imgproc opencv_imgcodecs Threads::Threads
  PRIVATE_LINK ${capture_private})
# Public: tests and the CLI ask which backends exist.
target_compile_definitions(artiface_capture PUBLIC ${capture_defs})
if(ARTIFACE_WITH_ARAVIS)
  # The GigE tests run a fake camera in-process: Aravis is public for them.
  target_link_libraries(artiface_capture PUBLIC PkgConfig::ARAVIS)
endif()
