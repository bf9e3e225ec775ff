find_package(GTest REQUIRED)
include(GoogleTest)
# Node.js runs the Khronos glTF-Validator (tests/js, installed by scripts/install-deps.sh --tests)
# on the .glb files the tests write.
find_program(NODE_EXECUTABLE node REQUIRED)

# Two test programs:
# - panoman_unit_tests: the library (tests/core mirrors core/), the GL-free render math and the
#   editor's model. It runs no program, so the sanitizer build (scripts/sanitize.sh, which builds
#   no programs) runs all of it.
# - panoman_e2e_tests: the end-to-end tests of tests/app, which run the real programs (model
#   builds, evaluation, fitting, crash safety, the editor under Xvfb). Release build only.
file(GLOB_RECURSE PANOMAN_UNIT_TEST_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/core/*_test.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/render/*_test.cpp)
list(APPEND PANOMAN_UNIT_TEST_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/app/editor_model_test.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/app/editor_timeline_test.cpp)
set(PANOMAN_TEST_DEFINITIONS
  PANOMAN_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp"
  PANOMAN_ASSETS_DIR="${PROJECT_SOURCE_DIR}/assets"
  PANOMAN_NODE="${NODE_EXECUTABLE}"
  PANOMAN_GLTF_VALIDATOR="${PROJECT_SOURCE_DIR}/tests/js/validate_gltf.mjs")
# One OpenMP thread per test process (ctest runs two at a time); huge pages for malloc, as the
# programs use them (app/omp_limit.h).
set(PANOMAN_TEST_ENVIRONMENT "OMP_THREAD_LIMIT=1;GLIBC_TUNABLES=glibc.malloc.hugetlb=1")

add_executable(panoman_unit_tests ${PANOMAN_UNIT_TEST_SOURCES})
# libzip: template_mesh_test reads human.dae out of the .zae itself, independently of core.
# stb: mesh_image_test decodes the PNGs it writes with stb_image.
target_link_libraries(panoman_unit_tests PRIVATE
  core editor_model render_math GTest::gtest_main nlohmann_json::nlohmann_json libzip::zip
  stb::headers)
target_compile_definitions(panoman_unit_tests PRIVATE ${PANOMAN_TEST_DEFINITIONS})
# Timeouts: no unit test takes a tenth of this in the Release build, nor a third of it under the
# sanitizers (docs/reliability.md has the measured times). The sanitizer build leaves out the
# unit tests that train or fit a whole --quick model (7 to 27 s each in Release, 8-14x that under
# ASan + UBSan): they run in the Release suite, and what they call is in the sanitizer run through
# the smaller tests of the same code.
set(PANOMAN_SANITIZER_SKIPPED_TESTS
  ThetaMlp.TrainedOnTheQuickDatasetBeatsTheBaselines ThetaMlp.ADatasetWithoutThetaTrainsNoThetaMlp
  Train.QuickModelKeepsTheInvariants Dataset.RejectsFoldersItCannotTrainOn
  Fit.RecoversAPoseOfATrainedModelFromItsFeaturePoints Fit.UnreachableTargetsGiveAFiniteMeshWithoutFolds
  Fit.MeetsPointAndParameterTargetsWithAFiniteUnfoldedMesh)
set(PANOMAN_UNIT_TEST_FILTER)
if(PANOMAN_FUZZ)
  list(JOIN PANOMAN_SANITIZER_SKIPPED_TESTS ":" skipped)
  set(PANOMAN_UNIT_TEST_FILTER TEST_FILTER "-${skipped}")
endif()
gtest_discover_tests(panoman_unit_tests DISCOVERY_TIMEOUT 120 ${PANOMAN_UNIT_TEST_FILTER}
  PROPERTIES TIMEOUT 300 LABELS unit ENVIRONMENT "${PANOMAN_TEST_ENVIRONMENT}")

# The layering check of core/ (cmake/check_layers.cmake): passes on the real tree, fails with its
# message on trees with one violation each. Runs in both builds.
add_test(NAME CoreLayering COMMAND ${CMAKE_COMMAND} -DROOT=${PROJECT_SOURCE_DIR}
  -DWORK=${CMAKE_CURRENT_BINARY_DIR}/layering -P ${CMAKE_CURRENT_SOURCE_DIR}/layering/layering_test.cmake)
set_tests_properties(CoreLayering PROPERTIES LABELS unit TIMEOUT 120)

if(PANOMAN_FUZZ)
  return()  # the sanitizer build (scripts/sanitize.sh) builds no programs to test end to end
endif()

file(GLOB PANOMAN_E2E_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/app/*_test.cpp)
list(REMOVE_ITEM PANOMAN_E2E_TEST_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/app/editor_model_test.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/app/editor_timeline_test.cpp)
add_executable(panoman_e2e_tests ${PANOMAN_E2E_TEST_SOURCES})
target_link_libraries(panoman_e2e_tests PRIVATE
  core editor_model render_math GTest::gtest_main nlohmann_json::nlohmann_json stb::headers)
set(PANOMAN_XVFB_DIR ${CMAKE_CURRENT_BINARY_DIR}/xvfb)
target_compile_definitions(panoman_e2e_tests PRIVATE ${PANOMAN_TEST_DEFINITIONS}
  PANOMAN_CLI="$<TARGET_FILE:panoman>"
  PANOMAN_EDITOR="$<TARGET_FILE:panoman-editor>"
  PANOMAN_BLENDER_CHECK="${PROJECT_SOURCE_DIR}/scripts/blender-check.sh"
  PANOMAN_TEST_XVFB_DIR="${PANOMAN_XVFB_DIR}")
add_dependencies(panoman_e2e_tests panoman panoman-editor)

# One Xvfb server for the whole run (fixture `xvfb`): the editor tests run the editor against
# it directly, so no test depends on xvfb-run's exit code or stderr.
add_test(NAME xvfb.start COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/support/xvfb_server.sh start
  ${PANOMAN_XVFB_DIR})
add_test(NAME xvfb.stop COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/support/xvfb_server.sh stop
  ${PANOMAN_XVFB_DIR})
set_tests_properties(xvfb.start PROPERTIES FIXTURES_SETUP xvfb TIMEOUT 60 LABELS e2e)
set_tests_properties(xvfb.stop PROPERTIES FIXTURES_CLEANUP xvfb TIMEOUT 60 LABELS e2e)
gtest_discover_tests(panoman_e2e_tests DISCOVERY_TIMEOUT 120 PROPERTIES TIMEOUT 600
  LABELS e2e FIXTURES_REQUIRED xvfb ENVIRONMENT "${PANOMAN_TEST_ENVIRONMENT}")

