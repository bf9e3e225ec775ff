find_package(GTest REQUIRED)
include(GoogleTest)
# Node.js runs the Khronos glTF-Validator (tests/js, installed by scripts/install-deps.sh --tests)
# on the .glb files the tests write.
find_program(NODE_EXECUTABLE node REQUIRED)

# Unit tests mirror core/ (tests/core/<module>_test.cpp); end-to-end tests run the real programs.
file(GLOB PANOMAN_TEST_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/core/*/*_test.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/app/*_test.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/render/*_test.cpp)
add_executable(panoman_tests ${PANOMAN_TEST_SOURCES})
# libzip: template_mesh_test reads human.dae out of the .zae itself, independently of core.
# stb: mesh_image_test decodes the PNGs it writes with stb_image.
target_link_libraries(panoman_tests PRIVATE
  core editor_model render_math GTest::gtest_main nlohmann_json::nlohmann_json libzip::zip
  stb::headers)
target_compile_definitions(panoman_tests PRIVATE
  PANOMAN_CLI="$<TARGET_FILE:panoman>"
  PANOMAN_EDITOR="$<TARGET_FILE:panoman-editor>"
  PANOMAN_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp"
  PANOMAN_ASSETS_DIR="${PROJECT_SOURCE_DIR}/assets"
  PANOMAN_NODE="${NODE_EXECUTABLE}"
  PANOMAN_GLTF_VALIDATOR="${PROJECT_SOURCE_DIR}/tests/js/validate_gltf.mjs")
add_dependencies(panoman_tests panoman panoman-editor)
gtest_discover_tests(panoman_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600
  ENVIRONMENT "OMP_THREAD_LIMIT=1;GLIBC_TUNABLES=glibc.malloc.hugetlb=1")
add_test(NAME CoreLayering COMMAND ${CMAKE_COMMAND} -DROOT=${PROJECT_SOURCE_DIR} -DWORK=${CMAKE_CURRENT_BINARY_DIR}/layering -P ${CMAKE_CURRENT_SOURCE_DIR}/layering/layering_test.cmake)
