// panoman-editor: the desktop editor (issue 6; DESIGN.md §5). main reads top to bottom as Dear
// ImGui's examples do: options, window, loop (poll, take the worker's mesh, new frame, panels,
// input, submit, draw), shutdown in reverse.
#include <epoxy/gl.h>
// epoxy before GLFW: GLFW must not pull in the system GL header first.
#include <GLFW/glfw3.h>
#include <imgui.h>
#include <imgui_impl_glfw.h>
#include <imgui_impl_opengl3.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>

#include "app/editor/editor_app.h"
#include "app/editor/editor_script.h"
#include "app/editor/posing.h"
#include "app/omp_limit.h"
#include "core/base/error.h"
#include "core/geometry/vertex_normals.h"
#include "core/io/atomic_file.h"
#include "core/io/mesh_image.h"
#include "core/rig/template_rig.h"
#include "render/renderer.h"
#include "render/skeleton_view.h"

#if defined(__SANITIZE_ADDRESS__)
#include <dlfcn.h>
#include <link.h>

#include <string_view>
#include <vector>
#endif

using namespace panoman;
using namespace panoman::editor;
using Clock = std::chrono::steady_clock;

namespace {

double secondsSince(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

#if defined(__SANITIZE_ADDRESS__)
/// Sanitizer build only (scripts/sanitize.sh). LeakSanitizer looks for leaks at exit, after
/// glfwTerminate has let libGLX_mesa dlclose Mesa's DRI driver (swrast_dri.so, llvmpipe): the
/// blocks the driver still reaches from its own globals then look leaked, with allocation stacks
/// in an unmapped module that no suppression can name. Keeping the loaded DRI drivers mapped
/// (RTLD_NODELETE) lets LeakSanitizer see those pointers; a block the driver really loses is
/// still reported, with its stack.
void keepGlDriversMapped() {
  std::vector<std::string> drivers;
  dl_iterate_phdr(
      [](dl_phdr_info* info, std::size_t, void* out) {
        const std::string_view name = info->dlpi_name != nullptr ? info->dlpi_name : "";
        if (name.find("/dri/") != std::string_view::npos && name.ends_with("_dri.so"))
          static_cast<std::vector<std::string>*>(out)->emplace_back(name);
        return 0;
      },
      &drivers);
  for (const std::string& d : drivers) dlopen(d.c_str(), RTLD_NOW | RTLD_NOLOAD | RTLD_NODELETE);
}
#endif

std::string defaultShaderDir() {
  if (const char* e = std::getenv("PANOMAN_SHADERS")) return e;
  return PANOMAN_SOURCE_SHADERS;
}

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

/// Frame and mesh-update rates of one scripted drag (for --stats).
struct DragMeasure {
  std::string kind;  // "slider", "handle" or "rotate"
  int frames = 0, meshUpdates = 0;
  double seconds = 0;
  double settle_s = -1;  // from the release to the final (refined) mesh; -1: not measured
  std::vector<double> frameMs, evalMs, solveMs;
};

/// Runs a script one frame at a time.
class ScriptRunner {
 public:
  explicit ScriptRunner(EditorScript script) : script_(std::move(script)) {}

  bool finished() const {
    return next_ >= script_.actions.size() && !inDrag_ && !waiting_ && !inTimeline_;
  }

  /// Called once per frame before the panels; may throw Error (the action at fault is named).
  void step(EditorState& s, bool resultArrived) {
    if (inDrag_) {
      dragFrame(s, resultArrived);
      return;
    }
    if (inTimeline_) {
      try {
        if (!timeline_.step(s, secondsSince(t0_))) return;
      } catch (const Error& e) {
        throw Error("script action " + std::to_string(timelineAction_) + ": " + e.what());
      }
      inTimeline_ = false;
      waiting_ = true;
    }
    if (waiting_) {
      if (!s.worker || (!s.docDirty && s.worker->idle() && s.shownRequest >= s.lastSubmitted)) {
        if (timing_) {
          // The action's final mesh is shown: how long it took (preset_apply_s, a rotation's
          // refinement after release).
          const double t = secondsSince(timedStart_);
          if (*timing_ == "preset")
            presetSeconds_.push_back(t);
          else if (!measures_.empty())
            measures_.back().settle_s = t;
          timing_.reset();
        }
        if (waitFrames_ > 0) {
          --waitFrames_;
          return;
        }
        waiting_ = false;
      } else {
        return;
      }
    }
    if (next_ >= script_.actions.size()) return;
    const ScriptAction& a = script_.actions[next_++];
    try {
      run(s, a);
    } catch (const Error& e) {
      throw Error("script action " + std::to_string(a.index) + " (" + a.verb + "): " + e.what());
    }
  }

  /// Whether a screenshot is due this frame (after rendering, before swapping).
  std::optional<std::string> takeScreenshotRequest() {
    std::optional<std::string> r = std::move(screenshot_);
    screenshot_.reset();
    return r;
  }
  std::vector<DragMeasure>& measures() { return measures_; }
  const std::vector<double>& presetSeconds() const { return presetSeconds_; }
  const TimelineScript& timeline() const { return timeline_; }

 private:
  EditorScript script_;
  std::size_t next_ = 0;
  bool waiting_ = true;  // the first action waits for the model's first mesh
  int waitFrames_ = 0;
  std::optional<std::string> screenshot_;
  std::vector<DragMeasure> measures_;
  std::vector<double> presetSeconds_;
  std::optional<std::string> timing_;  // the action whose final mesh is awaited, timed
  Clock::time_point timedStart_;
  // A joint rotated over frames.
  int rotateJoint_ = -1;
  Eigen::Vector3d rotateFrom_, rotateTo_;
  // A drag over frames.
  bool inDrag_ = false;
  int dragFrames_ = 0, dragFrame_ = 0;
  double* slider_ = nullptr;
  double sliderFrom_ = 0, sliderTo_ = 0;
  Eigen::Vector3d handleFrom_, handleTo_;
  Eigen::Vector3d ikFrom_, ikTo_;  // an IK handle's joint dragged over frames
  Clock::time_point dragStart_, lastFrame_;
  // A timeline action (app/editor/timeline.h) that runs over frames.
  TimelineScript timeline_;
  bool inTimeline_ = false;
  int timelineAction_ = 0;
  Clock::time_point t0_ = Clock::now();

  void requireModel(const EditorState& s) {
    if (!s.model) throw Error("no model loaded: " + s.modelError);
  }
  /// Joint actions wait for the rig and the pose library (loaded on a thread at start).
  void requirePosing(EditorState& s) {
    if (s.skeleton.names.empty()) throw Error("this model has no skeleton to pose by joints");
    takePosing(s, true);
    if (!canPoseJoints(s)) throw Error("posing by joints is unavailable: " + s.status);
  }

  void run(EditorState& s, const ScriptAction& a) {
    const nlohmann::json& j = a.args;
    const std::string& v = a.verb;
    waiting_ = true;
    if (v == "screenshot") {
      screenshot_ = j["screenshot"].get<std::string>();
      return;
    }
    if (v == "wait") {
      waitFrames_ = j["wait"].get<int>();
      return;
    }
    if (v == "view") {
      const std::string w = j["view"];
      s.camera.setView(w == "front"  ? render::ViewPreset::Front
                       : w == "side" ? render::ViewPreset::Side
                                     : render::ViewPreset::Top);
      return;
    }
    if (TimelineScript::handles(v, j)) {
      requireModel(s);
      waiting_ = false;
      timelineAction_ = a.index;
      inTimeline_ = !timeline_.start(s, v, j, secondsSince(t0_));
      if (!inTimeline_) waiting_ = true;
      return;
    }
    if (v == "frame") { frameAll(s); return; }
    if (v == "orbit") { s.camera.orbit(j["orbit"][0].get<double>(), j["orbit"][1].get<double>()); return; }
    if (v == "zoom") { s.camera.zoom(j["zoom"].get<double>()); return; }
    if (v == "wireframe") { s.wireframe = j["wireframe"].get<bool>(); return; }
    if (v == "grid") { s.grid = j["grid"].get<bool>(); return; }
    requireModel(s);
    if (v == "set") {
      paramRef(s.doc.params, *s.model, j["set"].get<std::string>()) = j["value"].get<double>();
      changed(s);
      commit(s);
    } else if (v == "slider") {
      slider_ = &paramRef(s.doc.params, *s.model, j["slider"].get<std::string>());
      sliderFrom_ = *slider_;
      sliderTo_ = j["to"].get<double>();
      startDrag("slider", j["frames"].get<int>());
    } else if (v == "pin") {
      pinVertex(s, j["pin"].get<int>());
    } else if (v == "pin_at") {
      // Window pixels, as a mouse click gives them.
      const int vertex = pickVertex(s, j["pin_at"][0].get<double>() - s.viewport_x,
                                    j["pin_at"][1].get<double>());
      if (vertex < 0) throw Error("no part of the body under that pixel");
      pinVertex(s, vertex);
    } else if (v == "unpin") {
      const int vertex = j["unpin"].get<int>();
      int k = -1;
      for (std::size_t i = 0; i < s.doc.handles.size(); ++i)
        if (s.doc.handles[i].vertex == vertex) k = static_cast<int>(i);
      if (k < 0) throw Error("vertex " + std::to_string(vertex) + " is not pinned");
      removeHandle(s, k);
    } else if (v == "drag") {
      const int vertex = j["drag"].get<int>();
      pinVertex(s, vertex);
      beginHandleDrag(s, s.activeHandle);
      handleFrom_ = s.doc.handles[static_cast<std::size_t>(s.activeHandle)].target;
      handleTo_ = {j["to"][0].get<double>(), j["to"][1].get<double>(), j["to"][2].get<double>()};
      startDrag("handle", j["frames"].get<int>());
    } else if (v == "clear_handles") {
      if (j["clear_handles"].get<bool>()) clearHandles(s);
    } else if (v == "undo") {
      for (int i = 0; i < j["undo"].get<int>(); ++i) undo(s);
    } else if (v == "redo") {
      for (int i = 0; i < j["redo"].get<int>(); ++i) redo(s);
    } else if (v == "reset") {
      resetParams(s, j["reset"].get<std::string>());
    } else if (v == "random_shape") {
      randomShape(s, j["random_shape"].get<std::uint64_t>());
    } else if (v == "inspect") {
      if (j["inspect"].is_null()) {
        s.inspectorOn = false;
      } else {
        s.inspected = parseComponent(j["inspect"].get<std::string>(), *s.model);
        s.inspectorOn = true;
        s.openInspector = true;
      }
    } else if (v == "save") {
      saveSessionFile(s, j["save"].get<std::string>());
    } else if (v == "load") {
      loadSessionFile(s, j["load"].get<std::string>());
    } else if (v == "export") {
      exportMesh(s, j["export"].get<std::string>());
    } else if (v == "rotate_joint") {
      requirePosing(s);
      const int joint = jointIndex(s, j["rotate_joint"].get<std::string>());
      const Eigen::Vector3d to(j["angles"][0].get<double>(), j["angles"][1].get<double>(),
                               j["angles"][2].get<double>());
      s.selectedJoint = joint;
      if (j.value("drag", false)) {
        rotateJoint_ = joint;
        rotateFrom_ = jointAngles(s, joint);
        rotateTo_ = to;
        startDrag("rotate", j.value("frames", 30));
      } else {
        setJointAngles(s, joint, to, false);
      }
    } else if (v == "ik") {
      requirePosing(s);
      beginIkDrag(s, ikHandleIndex(s, j["ik"].get<std::string>()));
      ikFrom_ = ikHandlePosition(s, s.activeIk);
      if (j.contains("to"))
        ikTo_ = {j["to"][0].get<double>(), j["to"][1].get<double>(), j["to"][2].get<double>()};
      else
        ikTo_ = ikFrom_ + Eigen::Vector3d(j["by"][0].get<double>(), j["by"][1].get<double>(),
                                          j["by"][2].get<double>());
      startDrag("ik", j.value("frames", 30));
    } else if (v == "select_joint") {
      requirePosing(s);
      s.selectedJoint =
          j["select_joint"].is_null() ? -1 : jointIndex(s, j["select_joint"].get<std::string>());
      if (s.selectedJoint >= 0) s.showPosing = 1;
    } else if (v == "preset") {
      requirePosing(s);
      timing_ = "preset";
      timedStart_ = Clock::now();
      s.showPosing = 2;
      applyPosePreset(s, j["preset"].get<std::string>(), j.value("amount", 1.0));
    } else if (v == "mirror") {
      requirePosing(s);
      mirrorPose(s, j["mirror"].get<std::string>());
    } else if (v == "symmetric") {
      s.symmetric = j["symmetric"].get<bool>();
    } else if (v == "skeleton") {
      s.skeletonOn = j["skeleton"].get<bool>();
      if (j.contains("xray")) s.skeletonXray = j["xray"].get<bool>();
    } else if (v == "save_pose") {
      requirePosing(s);
      savePoseToLibrary(s, j["save_pose"].get<std::string>());
    } else if (v == "export_morphs") {
      exportMorphs(s, j["export_morphs"].get<std::string>(),
                   j.value("components", std::vector<std::string>{}),
                   j.value("poses", std::vector<std::string>{}));
    }
  }

  void startDrag(const char* kind, int frames) {
    inDrag_ = true;
    waiting_ = false;
    dragFrames_ = frames;
    dragFrame_ = 0;
    DragMeasure m;
    m.kind = kind;
    measures_.push_back(std::move(m));
    dragStart_ = lastFrame_ = Clock::now();
  }

  void dragFrame(EditorState& s, bool resultArrived) {
    DragMeasure& m = measures_.back();
    const auto now = Clock::now();
    if (dragFrame_ > 0) {
      m.frameMs.push_back(std::chrono::duration<double, std::milli>(now - lastFrame_).count());
      if (resultArrived) {
        ++m.meshUpdates;
        if (m.kind == "slider" && s.times.eval_ms > 0) m.evalMs.push_back(s.times.eval_ms);
        if (m.kind == "handle") m.solveMs.push_back(s.times.solve_ms);
        if ((m.kind == "rotate" || m.kind == "ik") && s.times.eval_ms > 0)
          m.evalMs.push_back(s.times.eval_ms);
      }
    }
    lastFrame_ = now;
    if (dragFrame_ >= dragFrames_) {
      m.frames = dragFrames_;
      m.seconds = secondsSince(dragStart_);
      inDrag_ = false;
      waiting_ = true;
      if (m.kind == "slider") {
        commit(s);
      } else if (m.kind == "rotate") {
        endJointEdit(s);
        timing_ = "rotate";
        timedStart_ = Clock::now();
      } else if (m.kind == "ik") {
        endIkDrag(s);
        timing_ = "ik";
        timedStart_ = Clock::now();
      } else {
        endHandleDrag(s);
      }
      return;
    }
    ++dragFrame_;
    const double t = static_cast<double>(dragFrame_) / dragFrames_;
    if (m.kind == "slider") {
      *slider_ = sliderFrom_ + t * (sliderTo_ - sliderFrom_);
      changed(s);
    } else if (m.kind == "rotate") {
      s.draggingJoint = true;
      setJointAngles(s, rotateJoint_, rotateFrom_ + t * (rotateTo_ - rotateFrom_), true);
    } else if (m.kind == "ik") {
      dragIkTo(s, ikFrom_ + t * (ikTo_ - ikFrom_));
    } else {
      dragHandleTo(s, handleFrom_ + t * (handleTo_ - handleFrom_));
    }
  }
};

nlohmann::json statsJson(const std::vector<DragMeasure>& ms,
                         const std::vector<double>& presetSeconds, double firstFrame_s,
                         double modelReady_s, const std::string& renderer) {
  nlohmann::json j;
  j["start_to_first_frame_s"] = firstFrame_s;
  j["start_to_model_mesh_s"] = modelReady_s;
  j["gl_renderer"] = renderer;
  for (const DragMeasure& m : ms) {
    nlohmann::json d;
    d["frames"] = m.frames;
    d["seconds"] = m.seconds;
    d["fps"] = m.seconds > 0 ? m.frames / m.seconds : 0.0;
    d["frame_ms_median"] = median(m.frameMs);
    d["frame_ms_max"] = m.frameMs.empty() ? 0.0 : *std::max_element(m.frameMs.begin(), m.frameMs.end());
    d["mesh_updates"] = m.meshUpdates;
    d["mesh_updates_per_s"] = m.seconds > 0 ? m.meshUpdates / m.seconds : 0.0;
    if (!m.evalMs.empty()) d["eval_ms_median"] = median(m.evalMs);
    if (!m.solveMs.empty()) d["solve_ms_median"] = median(m.solveMs);
    if (m.settle_s >= 0) d["refined_after_release_s"] = m.settle_s;
    j[m.kind].push_back(d);
    if (m.kind == "rotate") {
      // The last joint drag, at the top level (issue 19's targets): frames and mesh updates
      // per second while it moved, and the refined mesh after the release.
      j["rotate_fps"] = d["fps"];
      j["rotate_mesh_updates_per_s"] = d["mesh_updates_per_s"];
      if (m.settle_s >= 0) j["rotate_refined_s"] = m.settle_s;
    }
    if (m.kind == "ik") {
      // The last IK handle drag (issue 19: >= 20 fps while it moves).
      j["ik_fps"] = d["fps"];
      j["ik_mesh_updates_per_s"] = d["mesh_updates_per_s"];
      if (m.settle_s >= 0) j["ik_refined_s"] = m.settle_s;
    }
  }
  if (!presetSeconds.empty()) {
    // From the preset action to its final mesh: the slowest of the run, and each.
    j["preset_apply_s"] = *std::max_element(presetSeconds.begin(), presetSeconds.end());
    j["preset_apply_s_each"] = presetSeconds;
  }
  return j;
}

void glfwError(int code, const char* what) {
  std::fprintf(stderr, "panoman-editor: GLFW error %d: %s\n", code, what);
}

}  // namespace

int main(int argc, char** argv) {
  app::limitOpenMpThreads(argv);
  const auto start = Clock::now();
  CLI::App cli{"PanoMan Studio editor: shape and pose sliders, component inspector, handles, export"};
  std::string modelPath = builtinModelPath(), scriptPath, screenshotPath, statsPath;
  cli.add_option("model", modelPath, "model file (.npz); default: the built-in model");
  cli.add_option("--script", scriptPath, "run the actions of this JSON file, then quit");
  cli.add_option("--screenshot", screenshotPath, "save a PNG of the last frame (with --script: after it)");
  cli.add_option("--stats", statsPath, "write start-up and drag frame rates as JSON (with --script)");
  std::string autosavePath;
  double autosaveInterval_s = 60.0;
  cli.add_option("--autosave", autosavePath,
                 "autosave file (default: $PANOMAN_AUTOSAVE or ~/.local/state/panoman/autosave.json; "
                 "scripted sessions autosave only when this is given)");
  cli.add_option("--autosave-interval", autosaveInterval_s, "seconds between autosaves (default 60)")
      ->check(CLI::NonNegativeNumber);
  try {
    cli.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return cli.exit(e);
  }
  const bool scripted = !scriptPath.empty() || !screenshotPath.empty();
  EditorScript script;
  try {
    if (!scriptPath.empty()) script = readEditorScript(scriptPath);
  } catch (const Error& e) {
    std::fprintf(stderr, "panoman-editor: %s\n", e.what());
    return 2;
  }

  glfwSetErrorCallback(scripted ? glfwError : [](int, const char*) {});
  if (!glfwInit()) {
    std::fprintf(stderr,
                 "panoman-editor: no display (%s). Run it headless with a script, e.g.\n"
                 "  xvfb-run -a -s '-screen 0 1280x800x24' build/bin/panoman-editor --script "
                 "S.json --screenshot OUT.png\n(an empty script {} renders the default view)\n",
                 std::getenv("DISPLAY") ? "cannot open DISPLAY" : "DISPLAY is not set");
    return 2;
  }
  glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 3);
  glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 3);
  glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
  glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GLFW_TRUE);
  GLFWwindow* window = glfwCreateWindow(script.width_px, script.height_px, "PanoMan Studio",
                                        nullptr, nullptr);
  if (window == nullptr) {
    std::fprintf(stderr, "panoman-editor: cannot create an OpenGL 3.3 core window on this display\n");
    glfwTerminate();
    return 2;
  }
  glfwMakeContextCurrent(window);
#if defined(__SANITIZE_ADDRESS__)
  keepGlDriversMapped();
#endif
  glfwSwapInterval(scripted ? 0 : 1);
  IMGUI_CHECKVERSION();
  ImGui::CreateContext();
  ImGui::GetIO().IniFilename = nullptr;  // no imgui.ini in the user's folder
  ImGui::StyleColorsDark();
  ImGui_ImplGlfw_InitForOpenGL(window, true);
  ImGui_ImplOpenGL3_Init("#version 330");
  const std::string glRenderer = reinterpret_cast<const char*>(glGetString(GL_RENDERER));

  int exitCode = 0;
  {
    std::optional<render::Renderer> renderer;
    std::optional<render::SkeletonView> skeletonView;
    EditorState s;
    std::string fatal;
    try {
      renderer.emplace(defaultShaderDir());
      skeletonView.emplace(defaultShaderDir());
    } catch (const Error& e) {
      fatal = e.what();
    }
    int fbw = 1, fbh = 1;
    glfwGetFramebufferSize(window, &fbw, &fbh);
    setWindowSize(s, fbw, fbh);
    if (fatal.empty()) {
      // The worker wakes the event loop when it publishes a mesh.
      openModel(s, modelPath, [] { glfwPostEmptyEvent(); });
      setWindowSize(s, fbw, fbh);
      frameAll(s);
      s.autosavePath = !autosavePath.empty() ? autosavePath : scripted ? "" : defaultAutosavePath();
      s.autosaveInterval_s = autosaveInterval_s;
      s.lastAutosave_s = 0.0;
      if (!scripted) findAutosave(s);
      if (s.model)
        renderer->setTopology(s.model->numVertices(), s.model->faces, s.model->edges);
      else if (scripted)
        fatal = s.modelError;
    }
    if (!fatal.empty()) {
      // Interactive without a model: the window shows the dialog (s.modelError) instead.
      std::fprintf(stderr, "panoman-editor: %s\n", fatal.c_str());
      if (scripted || !renderer) exitCode = 2;
    }
    std::optional<ScriptRunner> runner;
    if (scripted && exitCode == 0) runner.emplace(script);

    // One frame: panels (and viewport input unless scripted), submit, upload, draw.
    auto drawFrame = [&](bool input) {
      ImGui_ImplOpenGL3_NewFrame();
      ImGui_ImplGlfw_NewFrame();
      ImGui::NewFrame();
      drawPanels(s);
      if (input) handleViewportInput(s);
      submitIfDirty(s);
      ImGui::Render();
      if (s.meshDirty && s.model) {
        if (s.N.rows() != s.V.rows()) s.N = vertexNormals(s.V, s.model->faces);
        renderer->setGeometry(s.V, s.N);
        if (s.dressing) {
          const Points E = eyesOf(*s.dressing, s.V);
          renderer->setPart(E, vertexNormals(E, s.dressing->eyes.rest.F), s.dressing->eyes.rest.F,
                            glm::vec3(0.92f, 0.92f, 0.90f));
        }
        s.meshDirty = false;
      }
      if (s.coloursDirty) {
        renderer->setColours(s.colours);
        s.coloursDirty = false;
      }
      render::SceneView view;
      view.camera = s.camera;
      view.x_px = s.viewport_x;
      view.width_px = s.viewport_w;
      view.height_px = s.viewport_h;
      view.wireframe = s.wireframe;
      view.grid = s.grid;
      view.groundY_m = s.groundY_m;
      view.colours = s.coloured.has_value();
      for (std::size_t i = 0; i < s.doc.handles.size(); ++i) {
        const Eigen::Vector3d& t = s.doc.handles[i].target;
        view.handles.push_back({{t.x(), t.y(), t.z()}, static_cast<int>(i) == s.activeHandle});
      }
      renderer->draw(view);
      if (s.skeletonOn && s.skeletonJoints.rows() > 0) {
        render::SkeletonOverlay o;
        for (Eigen::Index j = 0; j < s.skeletonJoints.rows(); ++j)
          o.joints.emplace_back(s.skeletonJoints(j, 0), s.skeletonJoints(j, 1),
                                s.skeletonJoints(j, 2));
        o.parents = s.skeleton.parents;
        o.selected = s.selectedJoint;
        o.xray = s.skeletonXray;
        if (s.rig && s.selectedJoint >= 0) {
          const JointGizmo g = jointGizmo(s, s.selectedJoint);
          for (int k = 0; k < 3; ++k)
            for (const Eigen::Vector3d& q : g.rings[static_cast<std::size_t>(k)])
              o.rings[static_cast<std::size_t>(k)].emplace_back(q.x(), q.y(), q.z());
          o.activeRing = s.draggingGizmo ? s.gizmoRing : -1;
        }
        if (s.ikOn && s.rig)
          for (std::size_t k = 0; k < s.ikHandles.size(); ++k) {
            o.handles.push_back(s.ikHandles[k].joint);
            if (static_cast<int>(k) == s.activeIk && s.draggingIk)
              o.activeHandle = s.ikHandles[k].joint;
          }
        skeletonView->draw(o, s.camera, s.viewport_x, s.viewport_w, s.viewport_h);
      }
      ImGui_ImplOpenGL3_RenderDrawData(ImGui::GetDrawData());
    };

    double firstFrame_s = -1, modelMesh_s = -1;
    int framesThisSecond = 0;
    auto fpsStart = Clock::now();
    while (exitCode == 0 && !glfwWindowShouldClose(window)) {
      const bool animating = (s.worker && !s.worker->idle()) || s.draggingHandle || s.draggingIk ||
                             s.draggingGizmo || runner || timelineBusy(s);
      if (animating)
        glfwPollEvents();
      else
        glfwWaitEventsTimeout(0.25);
      glfwGetFramebufferSize(window, &fbw, &fbh);
      if (fbw <= 0 || fbh <= 0) continue;  // minimised
      setWindowSize(s, fbw, fbh);
      const bool arrived = takeResult(s);
      if (arrived && modelMesh_s < 0) modelMesh_s = secondsSince(start);
      updateTimeline(s, arrived, secondsSince(start));
      std::optional<std::string> shot;
      try {
        if (runner) {
          if (runner->finished()) {
            // The script is done and the mesh is up to date: screenshot, stats, quit.
            drawFrame(false);
            if (firstFrame_s < 0) firstFrame_s = secondsSince(start);
            if (!screenshotPath.empty())
              writePng(screenshotPath, renderer->readPixels(s.window_w, s.window_h));
            if (!statsPath.empty()) {
              nlohmann::json st = statsJson(runner->measures(), runner->presetSeconds(),
                                            firstFrame_s, modelMesh_s, glRenderer);
              st.update(runner->timeline().stats());  // playback_fps, scrub_s, ...
              writeFileAtomically(statsPath, st.dump(1) + "\n");
            }
            break;
          }
          runner->step(s, arrived);
          shot = runner->takeScreenshotRequest();
        }
        drawFrame(!runner);
        if (shot) writePng(*shot, renderer->readPixels(s.window_w, s.window_h));
      } catch (const Error& e) {
        std::fprintf(stderr, "panoman-editor: %s\n", e.what());
        exitCode = 2;
        break;
      }
      glfwSwapBuffers(window);
      if (firstFrame_s < 0) firstFrame_s = secondsSince(start);
      autosaveIfDue(s, secondsSince(start));
      ++framesThisSecond;
      const double el = secondsSince(fpsStart);
      if (el >= 0.5) {
        s.times.fps = framesThisSecond / el;
        framesThisSecond = 0;
        fpsStart = Clock::now();
      }
    }
    if (exitCode == 0) removeAutosave(s);  // a clean exit: nothing to restore next time
  }
  ImGui_ImplOpenGL3_Shutdown();
  ImGui_ImplGlfw_Shutdown();
  ImGui::DestroyContext();
  glfwDestroyWindow(window);
  glfwTerminate();
  return exitCode;
}
