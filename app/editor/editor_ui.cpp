// The editor's ImGui panels and viewport input (the only file besides editor_main.cpp that
// includes ImGui). Panels edit EditorState; the frame loop submits the document afterwards.
#include <GLFW/glfw3.h>
#include <imgui.h>
#include <imgui_stdlib.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <random>

#include "app/editor/editor_app.h"
#include "app/editor/posing.h"
#include "app/editor/posing_panel.h"
#include "core/base/error.h"
#include "render/picking.h"

namespace panoman::editor {

namespace {

constexpr double kAlphaRange = 3.0, kBetaRange = 2.0;

bool parameterSlider(EditorState& s, const char* label, double& value, double range,
                     double neutral) {
  const double lo = -range, hi = range;
  ImGui::PushID(label);
  ImGui::SetNextItemWidth(-90.0f);
  bool edited = ImGui::SliderScalar(label, ImGuiDataType_Double, &value, &lo, &hi, "%.3f");
  if (edited) changed(s);
  if (ImGui::IsItemDeactivatedAfterEdit()) commit(s);
  const bool hovered = ImGui::IsItemHovered();
  ImGui::SameLine(ImGui::GetContentRegionMax().x - 22.0f);
  if (ImGui::SmallButton("x")) {
    value = neutral;
    changed(s);
    commit(s);
    edited = true;
  }
  ImGui::PopID();
  return hovered;
}

void shapePanel(EditorState& s) {
  if (!ImGui::CollapsingHeader("Shape", ImGuiTreeNodeFlags_DefaultOpen)) return;
  Eigen::VectorXd& a = s.doc.params.alpha;
  if (a.size() < kModelShapeComponents) {
    const Eigen::Index old = a.size();
    a.conservativeResize(kModelShapeComponents);
    a.tail(kModelShapeComponents - old).setZero();
  }
  // The semantic controls above the components, in step with them.
  syncSemantic(s);
  if (s.model && s.model->semanticMap.rows() > 0) {
    SemanticShape& m = s.semantic;
    double height = m.height_cm.value_or(s.bodyHeight_cm);
    bool edited = false, done = false;
    auto slider = [&](const char* label, double& v, double lo, double hi, const char* fmt) {
      ImGui::SetNextItemWidth(-90.0f);
      edited |= ImGui::SliderScalar(label, ImGuiDataType_Double, &v, &lo, &hi, fmt);
      done |= ImGui::IsItemDeactivatedAfterEdit();
    };
    slider("gender", m.gender, 0.0, 1.0, "%.2f (0 female, 1 male)");
    slider("age", m.ageYears, 1.0, 90.0, "%.0f years");
    slider("muscle", m.muscle, 0.0, 1.0, "%.2f");
    slider("weight", m.weight, 0.0, 1.0, "%.2f");
    slider("height", height, 60.0, 240.0, "%.1f cm");
    if (edited) {
      m.height_cm = height;
      applySemantic(s);
    }
    if (done) commit(s);
    ImGui::Text("height %.1f cm, weight about %.0f kg", s.bodyHeight_cm, s.bodyWeight_kg);
    ImGui::Separator();
  } else {
    ImGui::Text("height %.1f cm, weight about %.0f kg", s.bodyHeight_cm, s.bodyWeight_kg);
  }
  for (int i = 0; i < kModelShapeComponents; ++i) {
    const std::string label = "alpha " + std::to_string(i);
    parameterSlider(s, label.c_str(), a[i], kAlphaRange, 0.0);
  }
  if (ImGui::Button("Reset shape")) resetParams(s, "shape");
  ImGui::SameLine();
  if (ImGui::Button("Random shape")) randomShape(s, std::random_device{}());
}

void posePanel(EditorState& s) {
  if (!ImGui::CollapsingHeader("Pose", ImGuiTreeNodeFlags_DefaultOpen)) return;
  ImGui::SetNextItemWidth(-1.0f);
  ImGui::InputTextWithHint("##filter", "filter, e.g. ra 1", &s.filter);
  const ModelParams neutral = neutralParams(*s.model);
  if (!ImGui::BeginTabBar("groups")) return;
  for (int g = 0; g < kModelGroups; ++g) {
    if (!ImGui::BeginTabItem(kModelGroupNames[g])) continue;
    if (ImGui::Button("Reset group")) resetParams(s, kModelGroupNames[g]);
    if (g == kGroupFace && !s.facePresets.empty()) {
      // One-click expressions: a preset's face betas at the strength, in place of the face's.
      const std::string current =
          s.facePresets[static_cast<std::size_t>(std::clamp(
                            s.facePreset, 0, static_cast<int>(s.facePresets.size()) - 1))]
              .name;
      ImGui::SetNextItemWidth(150.0f);
      if (ImGui::BeginCombo("##preset", current.c_str())) {
        for (int p = 0; p < static_cast<int>(s.facePresets.size()); ++p)
          if (ImGui::Selectable(s.facePresets[static_cast<std::size_t>(p)].name.c_str(),
                                p == s.facePreset))
            s.facePreset = p;
        ImGui::EndCombo();
      }
      ImGui::SameLine();
      float strength = static_cast<float>(s.facePresetStrength);
      ImGui::SetNextItemWidth(90.0f);
      if (ImGui::SliderFloat("##strength", &strength, 0.0f, 1.5f, "%.2f"))
        s.facePresetStrength = strength;
      ImGui::SameLine();
      if (ImGui::Button("Apply")) applyFacePreset(s, s.facePreset, s.facePresetStrength);
    }
    if (g != kGroupFace) ImGui::Checkbox("by region", &s.sortByRegion);
    ImGui::BeginChild("sliders", ImVec2(0, 260), true);
    // Each slider: its label (kind, index and the component's name or face unit) and its ref;
    // by region, sorted by the name (region first), else rl then ra in index order.
    std::vector<std::pair<std::string, ComponentRef>> rows;
    for (int k = 0; k < kModelKinds; ++k) {
      const int K = s.model->numComponents(k, g);
      for (int i = 0; i < K; ++i) {
        std::string label = std::string(kModelKindNames[k]) + " " + std::to_string(i);
        if (g == kGroupFace && i < static_cast<int>(s.faceLabels[k].size()))
          label += "  " + s.faceLabels[k][static_cast<std::size_t>(i)];
        const auto& names = s.componentNames[k][g];
        if (i < static_cast<int>(names.size())) label += "  " + names[static_cast<std::size_t>(i)];
        if (!s.filter.empty() && label.find(s.filter) == std::string::npos) continue;
        rows.emplace_back(label, ComponentRef{k, g, i});
      }
    }
    if (s.sortByRegion && g != kGroupFace)
      std::stable_sort(rows.begin(), rows.end(), [&](const auto& a, const auto& b) {
        const auto name = [&](const ComponentRef& c) -> const std::string& {
          static const std::string none;
          const auto& n = s.componentNames[c.kind][c.group];
          return c.index < static_cast<int>(n.size()) ? n[static_cast<std::size_t>(c.index)] : none;
        };
        return name(a.second) < name(b.second);
      });
    for (const auto& [label, c] : rows)
      if (parameterSlider(s, label.c_str(), s.doc.params.beta[c.kind][c.group][c.index], kBetaRange,
                          neutral.beta[c.kind][c.group][c.index]))
        s.hovered = c;
    ImGui::EndChild();
    ImGui::EndTabItem();
  }
  ImGui::EndTabBar();
}

void legend(const EditorState& s, const char* unit) {
  ImDrawList* dl = ImGui::GetWindowDrawList();
  const ImVec2 p = ImGui::GetCursorScreenPos();
  const float w = ImGui::GetContentRegionAvail().x, h = 14.0f;
  const int steps = 32;
  Eigen::VectorXd t(steps + 1);
  for (int i = 0; i <= steps; ++i) t[i] = static_cast<double>(i) / steps;
  const VertexColours c = colourMap(t, 0.0, 1.0);
  for (int i = 0; i < steps; ++i) {
    const float x0 = p.x + w * static_cast<float>(i) / steps, x1 = p.x + w * static_cast<float>(i + 1) / steps;
    dl->AddRectFilled(ImVec2(x0, p.y), ImVec2(x1, p.y + h),
                      ImGui::ColorConvertFloat4ToU32(ImVec4(c(i, 0), c(i, 1), c(i, 2), 1.0f)));
  }
  ImGui::Dummy(ImVec2(w, h));
  ImGui::Text("0");
  ImGui::SameLine(std::max(0.0f, w - 100.0f));
  ImGui::Text("%.3g %s", s.coloursMap.scaleTop, unit);
  ImGui::TextDisabled("95th percentile of the support; largest %.3g", s.coloursMap.maxAbs);
}

void inspectorPanel(EditorState& s) {
  const bool bringIntoView = s.openInspector;
  if (s.openInspector) {
    ImGui::SetNextItemOpen(true);
    s.openInspector = false;
  }
  if (!ImGui::CollapsingHeader("Component inspector")) return;
  if (bringIntoView) ImGui::SetScrollHereY(0.0f);
  ImGui::Checkbox("Show on the mesh", &s.inspectorOn);
  ComponentRef& c = s.inspected;
  const char* kinds[] = {"rl (edge length)", "ra (dihedral angle)"};
  ImGui::Combo("kind", &c.kind, kinds, 2);
  ImGui::Combo("group", &c.group, kModelGroupNames, kModelGroups);
  const int K = s.model->numComponents(c.kind, c.group);
  c.index = std::clamp(c.index, 0, std::max(0, K - 1));
  ImGui::SliderInt("component", &c.index, 0, std::max(0, K - 1));
  if (ImGui::ArrowButton("prev", ImGuiDir_Left)) c.index = std::max(0, c.index - 1);
  ImGui::SameLine();
  if (ImGui::ArrowButton("next", ImGuiDir_Right)) c.index = std::min(K - 1, c.index + 1);
  ImGui::SameLine();
  ImGui::Text("%s", componentLabel(s, c).c_str());
  if (K > 0) {
    const ComponentMap m = s.coloured == c ? s.coloursMap : componentMap(*s.model, c);
    ImGui::Text("non-zeros %d of %d edges, support %d vertices", m.nonzeros,
                s.model->numEdges(), m.supportVertices);
    if (s.coloured) legend(s, s.coloured->kind == kKindRl ? "(RL)" : "rad");
  }
}

void handlesPanel(EditorState& s) {
  if (!ImGui::CollapsingHeader("Handles", ImGuiTreeNodeFlags_DefaultOpen)) return;
  ImGui::TextWrapped("Ctrl+click the body to pin a vertex; drag a marker to move it.");
  ImGui::Checkbox("Keep the feet planted", &s.keepFeet);
  if (ImGui::IsItemEdited()) changed(s);
  int remove = -1;
  for (std::size_t i = 0; i < s.doc.handles.size(); ++i) {
    const EditorHandle& h = s.doc.handles[i];
    ImGui::PushID(static_cast<int>(i));
    const bool sel = s.activeHandle == static_cast<int>(i);
    const std::string label = "vertex " + std::to_string(h.vertex);
    if (ImGui::Selectable(label.c_str(), sel, 0, ImVec2(120, 0))) s.activeHandle = static_cast<int>(i);
    ImGui::SameLine();
    ImGui::Text("(%.3f, %.3f, %.3f)", h.target.x(), h.target.y(), h.target.z());
    ImGui::SameLine();
    if (ImGui::SmallButton("delete")) remove = static_cast<int>(i);
    ImGui::PopID();
  }
  if (remove >= 0) removeHandle(s, remove);
  if (!s.doc.handles.empty() && ImGui::Button("Clear handles")) clearHandles(s);
}

void filePanel(EditorState& s) {
  if (!ImGui::CollapsingHeader("Files")) return;
  ImGui::InputText("pose file", &s.sessionPath);
  if (ImGui::Button("Save pose")) guarded(s, [&] {
      saveSessionFile(s, s.sessionPath);
      s.status = "saved " + s.sessionPath;
    });
  ImGui::SameLine();
  if (ImGui::Button("Load pose")) guarded(s, [&] {
      loadSessionFile(s, s.sessionPath);
      s.status = "loaded " + s.sessionPath;
    });
  ImGui::Separator();
  ImGui::InputText("export to", &s.exportPath);
  if (ImGui::Button("Export mesh (.glb / .obj)")) guarded(s, [&] {
      exportMesh(s, s.exportPath);
      s.status = "exported " + s.exportPath;
    });
  ImGui::Separator();
  ImGui::TextWrapped("Morph targets: the rest mesh with the listed components (each at 1) and "
                     "pose files as glTF morph targets.");
  ImGui::InputTextWithHint("components", "body.ra.0, face.rl.3", &s.morphComponents);
  if (ImGui::Button("Add the inspected component")) {
    if (!s.morphComponents.empty()) s.morphComponents += ", ";
    s.morphComponents += componentName(s.inspected);
  }
  ImGui::InputText("morph file", &s.morphPath);
  if (ImGui::Button("Export morph targets")) guarded(s, [&] {
      std::vector<std::string> names;
      std::string cur;
      for (char ch : s.morphComponents + ",") {
        if (ch == ',' || ch == ' ') {
          if (!cur.empty()) names.push_back(cur);
          cur.clear();
        } else {
          cur += ch;
        }
      }
      std::vector<std::string> poses;
      if (std::filesystem::exists(s.sessionPath)) poses.push_back(s.sessionPath);
      exportMorphs(s, s.morphPath, names, poses);
      s.status = "exported " + s.morphPath;
    });
}

void viewPanel(EditorState& s) {
  if (!ImGui::CollapsingHeader("View")) return;
  if (ImGui::Button("Front")) s.camera.setView(render::ViewPreset::Front);
  ImGui::SameLine();
  if (ImGui::Button("Side")) s.camera.setView(render::ViewPreset::Side);
  ImGui::SameLine();
  if (ImGui::Button("Top")) s.camera.setView(render::ViewPreset::Top);
  ImGui::SameLine();
  if (ImGui::Button("Frame all")) frameAll(s);
  ImGui::Checkbox("Wireframe", &s.wireframe);
  ImGui::SameLine();
  ImGui::Checkbox("Grid", &s.grid);
  ImGui::TextWrapped(
      "Mouse: left drag orbits, right or Shift+left drag pans, wheel zooms. Keys: "
      "F frame, 1 / 3 / 7 front / side / top, W wireframe, X skeleton X-ray, click a joint "
      "to select it, Delete removes the "
      "selected handle, Ctrl+Z / Ctrl+Shift+Z undo / redo.");
}

void overlay(const EditorState& s) {
  ImGui::SetNextWindowPos(ImVec2(static_cast<float>(s.viewport_x + s.viewport_w) - 10.0f, 10.0f),
                          ImGuiCond_Always, ImVec2(1.0f, 0.0f));
  ImGui::SetNextWindowBgAlpha(0.45f);
  ImGui::Begin("##overlay", nullptr,
               ImGuiWindowFlags_NoDecoration | ImGuiWindowFlags_AlwaysAutoResize |
                   ImGuiWindowFlags_NoSavedSettings | ImGuiWindowFlags_NoFocusOnAppearing |
                   ImGuiWindowFlags_NoNav | ImGuiWindowFlags_NoInputs);
  ImGui::Text("%.0f fps", s.times.fps);
  ImGui::Text("evaluation %.1f ms", s.times.eval_ms);
  ImGui::Text("solve %.1f ms", s.times.solve_ms);
  ImGui::Text("%d handles", static_cast<int>(s.doc.handles.size()));
  if (!s.warning.empty()) {
    ImGui::PushTextWrapPos(360.0f);
    ImGui::TextColored(ImVec4(1.0f, 0.45f, 0.35f, 1.0f), "%s", s.warning.c_str());
    ImGui::PopTextWrapPos();
  }
  ImGui::End();
}

}  // namespace

void drawPanels(EditorState& s) {
  s.hovered.reset();
  if (s.model) {
    ImGui::SetNextWindowPos(ImVec2(0, 0), ImGuiCond_Always);
    ImGui::SetNextWindowSize(ImVec2(static_cast<float>(s.viewport_x > 0 ? s.viewport_x : kPanelWidth),
                                    static_cast<float>(s.window_h)),
                             ImGuiCond_Always);
    ImGui::Begin("PanoMan Studio", nullptr,
                 ImGuiWindowFlags_NoMove | ImGuiWindowFlags_NoResize | ImGuiWindowFlags_NoCollapse);
    if (ImGui::Button("Undo")) undo(s);
    ImGui::SameLine();
    if (ImGui::Button("Redo")) redo(s);
    ImGui::SameLine();
    if (ImGui::Button("Reset all")) resetParams(s, "all");
    shapePanel(s);
    posePanel(s);
    jointsPanel(s);
    poseLibraryPanel(s);
    handlesPanel(s);
    inspectorPanel(s);
    viewPanel(s);
    filePanel(s);
    timelinePanel(s);
    ImGui::Separator();
    ImGui::TextWrapped("%s", s.status.c_str());
    ImGui::End();
    overlay(s);
    timelineBar(s);
  }
  if (s.restoreOffer && !ImGui::IsPopupOpen("Restore")) ImGui::OpenPopup("Restore");
  ImGui::SetNextWindowPos(ImVec2(static_cast<float>(s.window_w) * 0.5f, static_cast<float>(s.window_h) * 0.5f), ImGuiCond_Always, ImVec2(0.5f, 0.5f));
  if (ImGui::BeginPopupModal("Restore", nullptr, ImGuiWindowFlags_AlwaysAutoResize | ImGuiWindowFlags_NoSavedSettings)) {
    ImGui::Text("The last session did not end normally.");
    ImGui::Text("Restore the pose autosaved in %s?", s.autosavePath.c_str());
    if (ImGui::Button("Restore")) {
      acceptRestore(s, true);
      ImGui::CloseCurrentPopup();
    }
    ImGui::SameLine();
    if (ImGui::Button("Discard")) {
      acceptRestore(s, false);
      ImGui::CloseCurrentPopup();
    }
    ImGui::EndPopup();
  }
  const std::string& message = s.model ? s.errorDialog : s.modelError;
  if (!message.empty() && !ImGui::IsPopupOpen(s.model ? "Error" : "No model")) ImGui::OpenPopup(s.model ? "Error" : "No model");
  const char* title = s.model ? "Error" : "No model";
  ImGui::SetNextWindowPos(ImVec2(static_cast<float>(s.window_w) * 0.5f, static_cast<float>(s.window_h) * 0.5f), ImGuiCond_Always, ImVec2(0.5f, 0.5f));
  ImGui::SetNextWindowSize(ImVec2(520, 0));
  if (ImGui::BeginPopupModal(title, nullptr, ImGuiWindowFlags_NoSavedSettings)) {
    ImGui::TextWrapped("%s", message.c_str());
    if (s.model) {
      if (ImGui::Button("OK")) {
        s.errorDialog.clear();
        ImGui::CloseCurrentPopup();
      }
    } else if (ImGui::Button("Quit")) {
      ImGui::CloseCurrentPopup();
      glfwSetWindowShouldClose(glfwGetCurrentContext(), GLFW_TRUE);
    }
    ImGui::EndPopup();
  }
  updateColours(s);
}

void handleViewportInput(EditorState& s) {
  if (!s.model) return;
  ImGuiIO& io = ImGui::GetIO();
  if (!io.WantCaptureKeyboard) {
    if (io.KeyCtrl && ImGui::IsKeyPressed(GLFW_KEY_Z)) {
      if (io.KeyShift) redo(s); else undo(s);
    } else if (io.KeyCtrl && ImGui::IsKeyPressed(GLFW_KEY_Y)) {
      redo(s);
    } else if (!io.KeyCtrl) {
      if (ImGui::IsKeyPressed(GLFW_KEY_F)) frameAll(s);
      if (ImGui::IsKeyPressed(GLFW_KEY_1)) s.camera.setView(render::ViewPreset::Front);
      if (ImGui::IsKeyPressed(GLFW_KEY_3)) s.camera.setView(render::ViewPreset::Side);
      if (ImGui::IsKeyPressed(GLFW_KEY_7)) s.camera.setView(render::ViewPreset::Top);
      if (ImGui::IsKeyPressed(GLFW_KEY_W)) s.wireframe = !s.wireframe;
      if (ImGui::IsKeyPressed(GLFW_KEY_X)) s.skeletonXray = !s.skeletonXray;
      if (ImGui::IsKeyPressed(GLFW_KEY_DELETE) && s.activeHandle >= 0) removeHandle(s, s.activeHandle);
    }
  }
  // A drag that started in the viewport keeps the mouse until release, even over a panel.
  if (s.draggingHandle) {
    const glm::dvec3 p = render::dragPoint(s.camera, s.dragAnchor, static_cast<double>(io.MousePos.x) - s.viewport_x, io.MousePos.y,
                                           s.viewport_w, s.viewport_h);
    dragHandleTo(s, Eigen::Vector3d(p.x, p.y, p.z));
    if (!io.MouseDown[0]) endHandleDrag(s);
    return;
  }
  if (s.draggingGizmo) {
    guarded(s, [&] {
      dragGizmoTo(s, static_cast<double>(io.MousePos.x) - s.viewport_x, io.MousePos.y);
    });
    if (!io.MouseDown[0]) endGizmoDrag(s);
    return;
  }
  if (s.draggingIk) {
    const glm::dvec3 p =
        render::dragPoint(s.camera, s.ikAnchor, static_cast<double>(io.MousePos.x) - s.viewport_x,
                          io.MousePos.y, s.viewport_w, s.viewport_h) +
        s.ikGrab;
    guarded(s, [&] { dragIkTo(s, Eigen::Vector3d(p.x, p.y, p.z)); });
    if (!io.MouseDown[0]) endIkDrag(s);
    return;
  }
  if (io.WantCaptureMouse) return;
  const double x = static_cast<double>(io.MousePos.x) - s.viewport_x, y = io.MousePos.y;
  if (io.MouseClicked[0]) {
    std::vector<glm::dvec3> markers;
    for (const EditorHandle& h : s.doc.handles) markers.push_back({h.target.x(), h.target.y(), h.target.z()});
    const int k = render::pickPoint(markers, s.camera, x, y, s.viewport_w, s.viewport_h, 9.0);
    if (k >= 0) {
      beginHandleDrag(s, k);
      return;
    }
    const int ring = io.KeyCtrl ? -1 : pickGizmoRing(s, x, y);
    if (ring >= 0) {
      guarded(s, [&] { beginGizmoDrag(s, ring, x, y); });
      return;
    }
    const int ik = io.KeyCtrl ? -1 : pickIkHandle(s, x, y);
    if (ik >= 0) {
      guarded(s, [&] {
        beginIkDrag(s, ik);
        s.ikGrab =
            s.ikAnchor - render::dragPoint(s.camera, s.ikAnchor, x, y, s.viewport_w, s.viewport_h);
      });
      return;
    }
    if (!io.KeyCtrl && clickSkeleton(s, x, y)) return;
    // Alt + click on the body: the bone under the cursor (a plain drag there orbits).
    if (io.KeyAlt && !io.KeyCtrl && clickSkeleton(s, x, y, true)) return;
    if (io.KeyCtrl) {
      const int v = pickVertex(s, x, y);
      if (v >= 0) guarded(s, [&] { pinVertex(s, v); });
      return;
    }
  }
  if (io.MouseDown[0] && !io.KeyShift && !io.KeyCtrl) s.camera.orbit(io.MouseDelta.x, io.MouseDelta.y);
  if (io.MouseDown[1] || (io.MouseDown[0] && io.KeyShift)) s.camera.pan(io.MouseDelta.x, io.MouseDelta.y, s.viewport_h);
  if (io.MouseWheel != 0.0f) s.camera.zoom(io.MouseWheel);
}

}  // namespace panoman::editor
