# render_math: camera and picking, GL-free (unit-tested without a window; STYLE.md item 6).
# render: the OpenGL objects and the renderer (libepoxy loads GL 3.3 core).
find_path(GLM_INCLUDE_DIR glm/glm.hpp REQUIRED)
add_library(render_math STATIC camera.cpp picking.cpp)
target_include_directories(render_math SYSTEM PUBLIC ${GLM_INCLUDE_DIR})
target_link_libraries(render_math PUBLIC core)
if(PANOMAN_FUZZ)
  return()  # the fuzz build needs only render_math (editor_model)
endif()
pkg_check_modules(EPOXY REQUIRED IMPORTED_TARGET epoxy)
add_library(render STATIC gl_objects.cpp renderer.cpp skeleton_view.cpp)
target_link_libraries(render PUBLIC render_math PkgConfig::EPOXY)
