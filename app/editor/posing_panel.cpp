#include "app/editor/posing_panel.h"

#include <imgui.h>
#include <imgui_stdlib.h>

#include <algorithm>
#include <filesystem>

#include "app/editor/posing.h"

namespace panoman::editor {

void jointsPanel(EditorState& s) {
  if (s.skeleton.names.empty()) return;
  const bool bringIntoView = s.showPosing == 1;
  if (bringIntoView) {
    ImGui::SetNextItemOpen(true);
    s.showPosing = 0;
  }
  if (!ImGui::CollapsingHeader("Joints", ImGuiTreeNodeFlags_DefaultOpen)) return;
  if (bringIntoView) ImGui::SetScrollHereY(0.0f);
  ImGui::Checkbox("Skeleton", &s.skeletonOn);
  ImGui::SameLine();
  ImGui::Checkbox("X-ray (X)", &s.skeletonXray);
  ImGui::SameLine();
  ImGui::Checkbox("Symmetric", &s.symmetric);
  ImGui::Checkbox("IK handles", &s.ikOn);
  ImGui::SameLine();
  ImGui::Checkbox("Feet planted", &s.keepFeet);
  if (s.ikOn && ImGui::IsItemHovered())
    ImGui::SetTooltip(
        "Drag a blue handle (hands, feet, head, pelvis) and its chain follows;\n"
        "planted feet stay where they are while the pelvis or a chain above moves.");
  if (!canPoseJoints(s)) {
    ImGui::TextDisabled("loading the skeleton and the pose library...");
    return;
  }
  const int J = static_cast<int>(s.skeleton.names.size());
  const char* current = s.selectedJoint >= 0
                            ? s.skeleton.names[static_cast<std::size_t>(s.selectedJoint)].c_str()
                            : "(click a joint)";
  ImGui::SetNextItemWidth(-90.0f);
  if (ImGui::BeginCombo("joint", current)) {
    for (int j = 0; j < J; ++j)
      if (ImGui::Selectable(s.skeleton.names[static_cast<std::size_t>(j)].c_str(),
                            j == s.selectedJoint))
        s.selectedJoint = j;
    ImGui::EndCombo();
  }
  if (s.selectedJoint >= 0 && s.selectedJoint < J) {
    const int j = s.selectedJoint;
    const JointAxes& lim = s.jointLimits[static_cast<std::size_t>(j)];
    Eigen::Vector3d d = jointAngles(s, j);
    const char* labels[3] = {"x flex", "y twist", "z side"};
    bool edited = false, done = false;
    for (int a = 0; a < 3; ++a) {
      double lo = lim.lower_deg[a], hi = lim.upper_deg[a];
      ImGui::SetNextItemWidth(-90.0f);
      edited |= ImGui::SliderScalar(labels[a], ImGuiDataType_Double, &d[a], &lo, &hi, "%.1f deg");
      done |= ImGui::IsItemDeactivatedAfterEdit();
    }
    if (edited)
      guarded(s, [&] {
        s.draggingJoint = true;
        setJointAngles(s, j, d, true);
      });
    if (done) endJointEdit(s);
    if (ImGui::Button("Reset joint")) guarded(s, [&] { resetJoint(s, j); });
    ImGui::SameLine();
  }
  if (ImGui::Button("Reset all joints")) resetAllJoints(s);
  if (ImGui::Button("Mirror pose")) guarded(s, [&] { mirrorPose(s, "pose"); });
  ImGui::SameLine();
  if (ImGui::Button("Copy L > R")) guarded(s, [&] { mirrorPose(s, "left_to_right"); });
  ImGui::SameLine();
  if (ImGui::Button("Copy R > L")) guarded(s, [&] { mirrorPose(s, "right_to_left"); });
  if (s.doc.jointsDeg.empty())
    ImGui::TextDisabled("not posed by joints (the beta sliders pose the body)");
  else
    ImGui::TextDisabled("posed by %d joints", static_cast<int>(s.doc.jointsDeg.size()));
}

void poseLibraryPanel(EditorState& s) {
  if (s.skeleton.names.empty()) return;
  const bool bringIntoView = s.showPosing == 2;
  if (bringIntoView) {
    ImGui::SetNextItemOpen(true);
    s.showPosing = 0;
  }
  if (!ImGui::CollapsingHeader("Pose library", ImGuiTreeNodeFlags_DefaultOpen)) return;
  if (bringIntoView) ImGui::SetScrollHereY(0.0f);
  if (!canPoseJoints(s)) {
    ImGui::TextDisabled("loading...");
    return;
  }
  std::vector<PosePreset>& presets = s.poseLibrary.presets;
  const int n = static_cast<int>(presets.size());
  s.libraryPreset = std::clamp(s.libraryPreset, 0, std::max(0, n - 1));
  ImGui::BeginChild("poses", ImVec2(0, 150), true);
  std::string category;
  for (int i = 0; i < n; ++i) {
    const PosePreset& p = presets[static_cast<std::size_t>(i)];
    if (p.category != category) {
      category = p.category;
      ImGui::TextDisabled("%s", category.c_str());
    }
    ImGui::PushID(i);
    if (bringIntoView && i == s.libraryPreset) ImGui::SetScrollHereY(0.5f);
    if (ImGui::Selectable(p.name.c_str(), i == s.libraryPreset,
                          ImGuiSelectableFlags_AllowDoubleClick)) {
      s.libraryPreset = i;
      if (ImGui::IsMouseDoubleClicked(0)) guarded(s, [&] { applyPosePreset(s, p.name, 1.0); });
    }
    ImGui::PopID();
  }
  ImGui::EndChild();
  if (n > 0) {
    const std::string name = presets[static_cast<std::size_t>(s.libraryPreset)].name;
    if (ImGui::Button("Apply")) guarded(s, [&] { applyPosePreset(s, name, 1.0); });
    ImGui::SameLine();
    float amount = static_cast<float>(s.libraryAmount);
    ImGui::SetNextItemWidth(120.0f);
    if (ImGui::SliderFloat("##amount", &amount, 0.0f, 1.0f, "%.2f")) s.libraryAmount = amount;
    ImGui::SameLine();
    if (ImGui::Button("Blend")) guarded(s, [&] { applyPosePreset(s, name, s.libraryAmount); });
  }
  ImGui::SetNextItemWidth(-90.0f);
  ImGui::InputText("name", &s.newPoseName);
  if (ImGui::Button("Save current pose"))
    guarded(s, [&] { s.status = "saved " + savePoseToLibrary(s, s.newPoseName); });
  ImGui::TextDisabled("%s", s.poseFolder.c_str());
}

bool clickSkeleton(EditorState& s, double x_px, double y_px, bool onBody) {
  int j = pickJoint(s, x_px, y_px);
  if (j < 0 && onBody) j = pickBone(s, x_px, y_px);
  if (j < 0) return false;
  s.selectedJoint = j;
  s.showPosing = 1;
  return true;
}

}  // namespace panoman::editor
