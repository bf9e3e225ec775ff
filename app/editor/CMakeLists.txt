# editor_model: the editor's state, document, worker, files and script — GL-free, so the tests
# link it. panoman-editor: the program (GLFW, Dear ImGui, OpenGL through render/).
find_package(Threads REQUIRED)
# GL-free: the fuzz targets of the session and script readers and the unit tests link it.
add_library(editor_model STATIC editor_doc.cpp session_file.cpp mesh_worker.cpp
  editor_script.cpp editor_app.cpp posing.cpp keyframes.cpp clip_player.cpp timeline.cpp)
target_link_libraries(editor_model PUBLIC core render_math nlohmann_json::nlohmann_json
  Threads::Threads)
if(PANOMAN_FUZZ)
  return()  # the sanitizer build needs only editor_model
endif()

add_executable(panoman-editor editor_main.cpp editor_ui.cpp posing_panel.cpp timeline_panel.cpp)
target_link_libraries(panoman-editor PRIVATE editor_model render imgui_backends CLI11::CLI11)
target_compile_definitions(panoman-editor PRIVATE
  PANOMAN_SOURCE_SHADERS="${PROJECT_SOURCE_DIR}/shaders")
