find_package(Qt6 6.4 REQUIRED COMPONENTS Test)
set(CMAKE_AUTOMOC ON)
add_executable(test_gui_model_page model_page_test.cc)
target_link_libraries(test_gui_model_page PRIVATE Artiface::gui Artiface::model Artiface::formats Qt6::Test)
target_compile_definitions(test_gui_model_page PRIVATE ARTIFACE_BINARY_DIR="${PROJECT_BINARY_DIR}")
artiface_set_warnings(test_gui_model_page)
# Offscreen: no display needed (the pages use no OpenGL widget).
add_test(NAME gui/model_page COMMAND test_gui_model_page)
set_tests_properties(gui/model_page PROPERTIES ENVIRONMENT "QT_QPA_PLATFORM=offscreen" TIMEOUT 300)
