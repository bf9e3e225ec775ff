# Posing and fitting the model: shell energy, drag, IK, ARAP, fit. Uses base .. model.
# CHOLMOD: the sparse Cholesky factors of the shell solver, the drag session and ARAP.
# Ceres: IK (ik.cpp) and the Ceres side of the shell solver (shell_solver_ceres.cpp).
file(GLOB PANOMAN_SOLVE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(panoman_solve STATIC ${PANOMAN_SOLVE_SOURCES})
target_link_libraries(panoman_solve PUBLIC panoman_model nlohmann_json::nlohmann_json
  PRIVATE SuiteSparse::CHOLMOD Ceres::ceres)
