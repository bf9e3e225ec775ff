# Header-only: the error type, text helpers and the parallel loop. Uses only the standard library.
add_library(panoman_base INTERFACE)
target_include_directories(panoman_base INTERFACE ${PROJECT_SOURCE_DIR})
