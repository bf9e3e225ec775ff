# File formats and the template on disk. Uses base and geometry. libzip: npz and the template's
# .zae; pugixml: the template's COLLADA; stb: PNG output; tinygltf: .glb; OpenMesh: OFF, STL
# and OM meshes.
file(GLOB PANOMAN_IO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(panoman_io STATIC ${PANOMAN_IO_SOURCES})
target_link_libraries(panoman_io PUBLIC panoman_geometry
  PRIVATE libzip::zip pugixml::pugixml stb::headers tinygltf::headers
          nlohmann_json::nlohmann_json OpenMeshCore)
