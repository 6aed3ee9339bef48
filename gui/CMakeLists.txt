# Artiface Studio (Qt6). Qt stays in this folder (docs/architecture.md).
find_package(Qt6 6.4 REQUIRED COMPONENTS Widgets Concurrent)
set(CMAKE_AUTOMOC ON)
artiface_add_library(NAME gui
  SRCS face_view.cc model_page.cc label_page.cc main_window.cc frame_overlay.cc image_convert.cc
       calibrate_page.cc record_page.cc sources.cc
       face_view.h model_page.h label_page.h main_window.h frame_overlay.h image_convert.h
       calibrate_page.h record_page.h sources.h
  PUBLIC_LINK Qt6::Widgets Qt6::Concurrent Artiface::model Artiface::formats Artiface::report
              Artiface::session Artiface::capture Artiface::calib Artiface::pipeline Artiface::synth
              Artiface::tracking)
# Qt's signals/emit keywords clash with glib (Aravis) and libcamera.
target_compile_definitions(artiface_gui PUBLIC QT_NO_KEYWORDS)
add_executable(artiface-studio main.cc)
target_link_libraries(artiface-studio PRIVATE Artiface::gui)
artiface_set_warnings(artiface-studio)
