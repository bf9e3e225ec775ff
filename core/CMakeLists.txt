# The model library. It links no GL, GLFW or ImGui (STYLE.md item 1).
file(GLOB PANOMAN_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
# makehuman importer (moves with core/io)
list(APPEND PANOMAN_CORE_SOURCES
  ${CMAKE_CURRENT_SOURCE_DIR}/io/makehuman.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/io/makehuman_json.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/io/makehuman_assets.cpp)
add_library(core STATIC ${PANOMAN_CORE_SOURCES})
target_include_directories(core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(core
  PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json
  PRIVATE libzip::zip pugixml::pugixml SuiteSparse::CHOLMOD stb::headers tinygltf::headers
          BLAS::BLAS)
target_compile_definitions(core PRIVATE PANOMAN_SOURCE_ASSETS="${PROJECT_SOURCE_DIR}/assets"
  PANOMAN_BUILTIN_MODEL="${PROJECT_BINARY_DIR}/share/panoman/panoman-model.npz")

