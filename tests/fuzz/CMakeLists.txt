# libFuzzer targets (PANOMAN_FUZZ=ON, clang; scripts/fuzz.sh builds and runs them). The
# top-level CMakeLists.txt instruments everything with ASan, UBSan and coverage; here only the
# targets link libFuzzer's main.
set(PANOMAN_FUZZ_TARGETS npz model obj ply off stl glb fit_targets session editor_script bvh
  mh_target mh_targets_npz mh_base_mesh mh_skeleton mh_weights mh_modifiers mh_clothes
  face_poseunits pose_preset)
foreach(name IN LISTS PANOMAN_FUZZ_TARGETS)
  add_executable(${name}_fuzz ${name}_fuzz.cpp)
  target_link_libraries(${name}_fuzz PRIVATE core)
  target_link_options(${name}_fuzz PRIVATE -fsanitize=fuzzer)
endforeach()
target_link_libraries(session_fuzz PRIVATE editor_model)
target_link_libraries(editor_script_fuzz PRIVATE editor_model)

# Writes the binary seeds of tests/fuzz/corpus (npz, model, binary PLY, binary STL, glb) with our own
# writers; run by hand when a format changes: build-fuzz/bin/panoman_fuzz_seeds tests/fuzz/corpus
add_executable(panoman_fuzz_seeds make_seeds.cpp)
target_link_libraries(panoman_fuzz_seeds PRIVATE core)

# `cmake --build build-fuzz --target fuzz_targets` (scripts/fuzz.sh): the targets and the seed
# writer, without the unit tests the shared sanitizer build may also hold.
add_custom_target(fuzz_targets)
foreach(name IN LISTS PANOMAN_FUZZ_TARGETS)
  add_dependencies(fuzz_targets ${name}_fuzz)
endforeach()
add_dependencies(fuzz_targets panoman_fuzz_seeds)
