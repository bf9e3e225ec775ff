# Meshes and what is computed on them. Uses base. CHOLMOD: reconstruct.cpp's sparse solves.
file(GLOB PANOMAN_GEOMETRY_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(panoman_geometry STATIC ${PANOMAN_GEOMETRY_SOURCES})
target_link_libraries(panoman_geometry PUBLIC panoman_base Eigen3::Eigen
  PRIVATE SuiteSparse::CHOLMOD)
