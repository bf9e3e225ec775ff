# The layering of core/ (core/README.md): a file of a layer includes headers of its own layer and
# of the layers below it, never one above; data does not use solve; base uses no layer; no file of
# core/ includes GL, GLFW, ImGui, glm, render/ or app/ (STYLE.md items 1 and 3), and every file
# lives in a layer.
#
#   cmake -DROOT=<folder holding core/> -P cmake/check_layers.cmake
#
# Prints one line per violation (file, include, rule) and fails; prints nothing when all is well.
# core/CMakeLists.txt runs it at build time; tests/layering/layering_test.cmake tests it.
cmake_minimum_required(VERSION 3.25)
if(NOT DEFINED ROOT)
  message(FATAL_ERROR "check_layers.cmake: pass -DROOT=<folder holding core/>")
endif()

# The layers in order, each with the layers it may use besides itself.
set(layers base geometry io rig model solve data)
string(REPLACE ";" ", " layer_names "${layers}")
set(uses_base "")
set(uses_geometry base)
set(uses_io base geometry)
set(uses_rig base geometry io)
set(uses_model base geometry io rig)
set(uses_solve base geometry io rig model)
set(uses_data base geometry io rig model)

file(GLOB_RECURSE files RELATIVE ${ROOT} ${ROOT}/core/*.h ${ROOT}/core/*.cpp)
list(SORT files)
set(violations 0)
foreach(file IN LISTS files)
  if(NOT file MATCHES "^core/([^/]+)/[^/]+$" OR NOT CMAKE_MATCH_1 IN_LIST layers)
    message(NOTICE "${file}: not in a layer: a file of core/ lives in core/<layer>/, one of "
      "${layer_names}")
    math(EXPR violations "${violations} + 1")
    continue()
  endif()
  set(layer ${CMAKE_MATCH_1})
  if(uses_${layer})
    string(REPLACE ";" ", " allowed "${uses_${layer}}")
    set(rule "core/${layer} may include only core/${layer} and the layers below it (${allowed})")
  else()
    set(rule "core/${layer} includes no other layer")
  endif()
  file(STRINGS ${ROOT}/${file} includes REGEX "^[ \t]*#[ \t]*include[ \t]*[<\"]")
  foreach(line IN LISTS includes)
    string(REGEX REPLACE "^[ \t]*#[ \t]*include[ \t]*([<\"][^>\"]*[>\"]).*$" "\\1" include
      "${line}")
    if(include MATCHES "^[<\"](GL|GLES2|GLES3|GLFW|glad|epoxy|glm|imgui|backends|render|app)/"
        OR include MATCHES "^[<\"]imgui[^/]*[>\"]$")
      message(NOTICE "${file}: includes ${include}: core/ never includes GL, GLFW, ImGui, glm, "
        "render/ or app/ (STYLE.md items 1 and 3)")
      math(EXPR violations "${violations} + 1")
    elseif(include MATCHES "^\"core/")
      if(NOT include MATCHES "^\"core/([^/\"]+)/" OR NOT CMAKE_MATCH_1 IN_LIST layers)
        message(NOTICE "${file}: includes ${include}: a header of core/ is included as "
          "\"core/<layer>/<name>.h\", <layer> one of ${layer_names}")
        math(EXPR violations "${violations} + 1")
      elseif(NOT CMAKE_MATCH_1 STREQUAL layer AND NOT CMAKE_MATCH_1 IN_LIST uses_${layer})
        message(NOTICE "${file}: includes ${include}: ${rule}")
        math(EXPR violations "${violations} + 1")
      endif()
    endif()
  endforeach()
endforeach()
if(violations GREATER 0)
  message(FATAL_ERROR "core/'s layering: ${violations} violation(s), listed above")
endif()
