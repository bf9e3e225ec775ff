cmake_minimum_required(VERSION 3.25)
project(PanoManStudio VERSION 0.1.0 LANGUAGES CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

option(PANOMAN_BUILD_TESTS "Build the GoogleTest suite" ON)
option(PANOMAN_WERROR "Treat warnings as errors" OFF)
# The sanitizer build, shared by fuzzing and the sanitizer suite (scripts/fuzz.sh,
# scripts/sanitize.sh): clang only; builds core, render_math, editor_model, the libFuzzer
# targets of the file readers (tests/fuzz) and, with PANOMAN_BUILD_TESTS, the unit tests
# (panoman_unit_tests), all with ASan and UBSan — not the programs, not the GL code, not the
# end-to-end tests. One compilation of the library serves both.
option(PANOMAN_FUZZ "Build the sanitizer build: fuzz targets and unit tests (clang)" OFF)
if(PANOMAN_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "PANOMAN_FUZZ needs clang (found ${CMAKE_CXX_COMPILER_ID}); configure "
      "with CC=clang CXX=clang++, as scripts/fuzz.sh does")
  endif()
  # Every object is instrumented for coverage and the sanitizers; only the fuzz targets link
  # libFuzzer's main (-fsanitize=fuzzer, tests/fuzz/CMakeLists.txt); in the unit tests the
  # coverage hooks are the sanitizer runtime's no-ops. A sanitizer report aborts.
  add_compile_options(-fno-omit-frame-pointer -fsanitize=fuzzer-no-link,address,undefined
    -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
endif()

add_compile_options(-Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion)
if(PANOMAN_WERROR)
  add_compile_options(-Werror)
endif()

# AddressSanitizer + UndefinedBehaviorSanitizer on everything this project builds (core, render,
# app, the editor, the ImGui backends, the tests); scripts/sanitize.sh builds with it and runs the
# whole suite. Any UB report is fatal (-fno-sanitize-recover), like ASan's. Use a
# RelWithDebInfo-like build type with it (sanitize.sh: -O2 -g1): -O0 makes the suite several
# times slower.
option(PANOMAN_SANITIZE "Build with -fsanitize=address,undefined" OFF)
if(PANOMAN_SANITIZE)
  set(PANOMAN_SANITIZE_FLAGS -fsanitize=address,undefined -fno-omit-frame-pointer
      -fno-sanitize-recover=undefined)
  add_compile_options(${PANOMAN_SANITIZE_FLAGS})
  add_link_options(${PANOMAN_SANITIZE_FLAGS})
endif()

# Every dependency is a Debian package installed by scripts/install-deps.sh.
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(libzip REQUIRED)
find_package(pugixml REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(BLAS REQUIRED)
# OpenMesh (libopenmesh-dev): Debian ships a CMake package file defining the target OpenMeshCore
# (and OpenMeshTools, unused), for its one configuration "None".
find_package(OpenMesh REQUIRED CONFIG)
find_library(CHOLMOD_LIBRARY cholmod REQUIRED)
find_path(CHOLMOD_INCLUDE_DIR cholmod.h PATH_SUFFIXES suitesparse REQUIRED)
add_library(SuiteSparse::CHOLMOD UNKNOWN IMPORTED)
set_target_properties(SuiteSparse::CHOLMOD PROPERTIES
  IMPORTED_LOCATION ${CHOLMOD_LIBRARY}
  INTERFACE_INCLUDE_DIRECTORIES ${CHOLMOD_INCLUDE_DIR})
# Ceres (libceres-dev, built with SuiteSparse): IK, the robust beta fit and the Ceres side of the
# shell solver comparison (README, Dependencies).
# After SuiteSparse::CHOLMOD: its FindSuiteSparse keeps a target already made.
find_package(Ceres 2.1 REQUIRED)
# stb (libstb-dev): headers only. We compile the parts we use ourselves (core/io/mesh_image.cpp for
# stb_image_write, the tests for stb_image) and do not link Debian's libstb. An imported target,
# so the headers are system headers and our warning flags do not apply to them.
find_package(PkgConfig REQUIRED)
pkg_check_modules(STB REQUIRED stb)
add_library(stb::headers INTERFACE IMPORTED)
set_target_properties(stb::headers PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${STB_INCLUDE_DIRS}")

# tinygltf (libtinygltf-dev): one header, whose implementation core/io/gltf_io.cpp compiles itself
# without image support, rather than Debian's libtinygltf.so. A system include, like stb above.
find_path(TINYGLTF_INCLUDE_DIR tiny_gltf.h REQUIRED)
add_library(tinygltf::headers INTERFACE IMPORTED)
set_target_properties(tinygltf::headers PROPERTIES INTERFACE_INCLUDE_DIRECTORIES
  "${TINYGLTF_INCLUDE_DIR}")

add_subdirectory(core)
if(PANOMAN_FUZZ)
  add_subdirectory(render)
  add_subdirectory(app/editor)
  add_subdirectory(tests/fuzz)
  if(PANOMAN_BUILD_TESTS)
    enable_testing()
    add_subdirectory(tests)
  endif()
  return()
endif()
add_subdirectory(third_party)
add_subdirectory(render)
add_subdirectory(app)

if(PANOMAN_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
