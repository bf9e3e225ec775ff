# The PanoMan model: its file, evaluation and training. Uses base, geometry, io and rig.
# BLAS: train.cpp's single-precision matrix products. Ceres: the robust beta fit's Ceres side
# (beta_fit.cpp).
file(GLOB PANOMAN_MODEL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(panoman_model STATIC ${PANOMAN_MODEL_SOURCES})
target_link_libraries(panoman_model PUBLIC panoman_rig nlohmann_json::nlohmann_json
  PRIVATE BLAS::BLAS Ceres::ceres)
