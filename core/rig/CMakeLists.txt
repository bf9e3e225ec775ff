# The template's skeleton, skinning, face rig and synthetic people. Uses base, geometry and io.
# CHOLMOD: skinning.cpp's bone-heat solves. The two paths are template_rig.cpp's: the source
# tree's assets and the built-in model.
file(GLOB PANOMAN_RIG_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(panoman_rig STATIC ${PANOMAN_RIG_SOURCES})
target_link_libraries(panoman_rig PUBLIC panoman_io
  PRIVATE SuiteSparse::CHOLMOD nlohmann_json::nlohmann_json)
target_compile_definitions(panoman_rig PRIVATE
  PANOMAN_SOURCE_ASSETS="${PROJECT_SOURCE_DIR}/assets"
  PANOMAN_BUILTIN_MODEL="${PROJECT_BINARY_DIR}/share/panoman/panoman-model.npz")
