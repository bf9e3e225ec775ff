# The model library, in layers (core/README.md). Each sub-folder is one library that links only
# the layers below it; check_layers.cmake fails the build when an #include points up. No layer
# links GL, GLFW or ImGui (STYLE.md item 1). The fuzz build builds every layer too.
add_subdirectory(base)
add_subdirectory(geometry)
add_subdirectory(io)
add_subdirectory(rig)
add_subdirectory(model)
add_subdirectory(solve)
add_subdirectory(data)

# `core`: all the layers, for app/, render/ and the tests.
add_library(core INTERFACE)
target_link_libraries(core INTERFACE panoman_base panoman_geometry panoman_io panoman_rig
  panoman_model panoman_solve panoman_data)

# The layering check runs at build time (and again whenever a file of core/ changes); every layer
# depends on it, so a violation stops the build before core compiles.
file(GLOB_RECURSE PANOMAN_CORE_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.h
  ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
set(PANOMAN_LAYERS_STAMP ${CMAKE_CURRENT_BINARY_DIR}/layers.checked)
add_custom_command(OUTPUT ${PANOMAN_LAYERS_STAMP}
  COMMAND ${CMAKE_COMMAND} -DROOT=${PROJECT_SOURCE_DIR}
          -P ${PROJECT_SOURCE_DIR}/cmake/check_layers.cmake
  COMMAND ${CMAKE_COMMAND} -E touch ${PANOMAN_LAYERS_STAMP}
  DEPENDS ${PANOMAN_CORE_FILES} ${PROJECT_SOURCE_DIR}/cmake/check_layers.cmake
  COMMENT "Checking the layers of core/"
  VERBATIM)
add_custom_target(core_layers ALL DEPENDS ${PANOMAN_LAYERS_STAMP})
foreach(layer geometry io rig model solve data)
  add_dependencies(panoman_${layer} core_layers)
endforeach()
