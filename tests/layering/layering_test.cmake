# The layering check (cmake/check_layers.cmake) passes on the real tree and fails, naming the
# file, the include and the rule, on small trees with one violation each. The trees are written
# under WORK (the build folder).
#
#   cmake -DROOT=<source folder> -DWORK=<scratch folder> -P tests/layering/layering_test.cmake
cmake_minimum_required(VERSION 3.25)
set(check ${ROOT}/cmake/check_layers.cmake)

function(run_check root result_var output_var)
  execute_process(COMMAND ${CMAKE_COMMAND} -DROOT=${root} -P ${check}
    RESULT_VARIABLE result OUTPUT_VARIABLE out ERROR_VARIABLE err)
  set(${result_var} ${result} PARENT_SCOPE)
  set(${output_var} "${out}${err}" PARENT_SCOPE)
endfunction()

run_check(${ROOT} result output)
if(NOT result EQUAL 0)
  message(FATAL_ERROR "the real tree fails the layering check:\n${output}")
endif()

# expect_fails(<file> <line> <message>): a tree of two allowed files plus <file>, which holds
# <line>, fails with the one line "<file>: <message>".
function(expect_fails file line expected)
  string(MAKE_C_IDENTIFIER ${file} name)
  set(tree ${WORK}/${name})
  file(REMOVE_RECURSE ${tree})
  file(WRITE ${tree}/core/base/error.h "#pragma once\n#include <string>\n")
  file(WRITE ${tree}/core/geometry/mesh.h "#pragma once\n#include \"core/base/error.h\"\n")
  file(WRITE ${tree}/${file} "#include \"core/base/error.h\"\n${line}\n")
  run_check(${tree} result output)
  if(result EQUAL 0)
    message(FATAL_ERROR "the check passed a tree where ${file} holds ${line}")
  endif()
  string(FIND "${output}" "${file}: ${expected}\n" at)
  if(at EQUAL -1)
    message(FATAL_ERROR "expected the line\n  ${file}: ${expected}\ngot\n${output}")
  endif()
endfunction()

set(below "and the layers below it")
set(gl "core/ never includes GL, GLFW, ImGui, glm, render/ or app/ (STYLE.md items 1 and 3)")
set(layers "base, geometry, io, rig, model, solve, data")
expect_fails(core/geometry/rla.cpp "#include \"core/io/npz.h\""
  "includes \"core/io/npz.h\": core/geometry may include only core/geometry ${below} (base)")
expect_fails(core/data/synth.cpp "#include \"core/solve/fit.h\"" "includes \"core/solve/fit.h\": \
core/data may include only core/data ${below} (base, geometry, io, rig, model)")
expect_fails(core/base/text.h "#include \"core/geometry/mesh.h\""
  "includes \"core/geometry/mesh.h\": core/base includes no other layer")
expect_fails(core/model/model.cpp "#include <GL/gl.h>" "includes <GL/gl.h>: ${gl}")
expect_fails(core/io/plot.cpp "#include \"imgui.h\"" "includes \"imgui.h\": ${gl}")
expect_fails(core/solve/ik.cpp "  #  include <glm/glm.hpp>" "includes <glm/glm.hpp>: ${gl}")
expect_fails(core/rig/skeleton.cpp "#include \"core/mesh.h\"" "includes \"core/mesh.h\": a header \
of core/ is included as \"core/<layer>/<name>.h\", <layer> one of ${layers}")
expect_fails(core/mesh.cpp "#include \"core/geometry/mesh.h\""
  "not in a layer: a file of core/ lives in core/<layer>/, one of ${layers}")
