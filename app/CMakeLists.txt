add_executable(panoman panoman_cli.cpp model_commands.cpp curve_command.cpp fit_command.cpp
  bench_drag.cpp bench_arap.cpp makehuman_command.cpp shapes_command.cpp export_commands.cpp
  expressions_command.cpp
  components_command.cpp)
target_link_libraries(panoman PRIVATE core CLI11::CLI11 nlohmann_json::nlohmann_json)

# CGAL (Debian's libcgal-dev, header-only) only for the ARAP peer in `panoman bench`, in one
# translation unit; without it the benchmark says so.
find_package(CGAL QUIET)
if(CGAL_FOUND)
  target_link_libraries(panoman PRIVATE CGAL::CGAL)
  set_source_files_properties(bench_arap.cpp PROPERTIES
    COMPILE_DEFINITIONS "PANOMAN_HAVE_CGAL;CGAL_EIGEN3_ENABLED")
else()
  message(STATUS "CGAL not found: `panoman bench` will skip the ARAP comparison")
endif()
add_subdirectory(editor)
