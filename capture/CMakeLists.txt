pkg_check_modules(FFMPEG REQUIRED IMPORTED_TARGET libavformat libavcodec libavutil libswscale)
artiface_add_library(NAME capture
  SRCS frame_source.cc lossless_codec.cc recording.cc async_recorder.cc video_file_source.cc image_sequence_source.cc
  PUBLIC_LINK Artiface::util opencv_core opencv_imgproc opencv_imgcodecs Threads::Threads
  PRIVATE_LINK PkgConfig::FFMPEG)
