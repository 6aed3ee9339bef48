# Architecture check: the layer table of docs/architecture.md against the includes.
add_test(NAME arch/layers
         COMMAND ${CMAKE_COMMAND} -DROOT=${PROJECT_SOURCE_DIR} -P ${CMAKE_CURRENT_SOURCE_DIR}/arch/check_layers.cmake)

foreach(module IN ITEMS model formats report synth calib capture tracking session pipeline cli gui)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt AND TARGET artiface_${module})
    add_subdirectory(${module})
  endif()
endforeach()
