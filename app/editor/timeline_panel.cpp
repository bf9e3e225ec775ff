// The timeline's ImGui panels (issue 20, item 2): the "Animation" section of the side panel and
// the bar along the bottom of the viewport (scrub, play / pause, loop, Stop).
#include <imgui.h>
#include <imgui_stdlib.h>

#include <cstdio>
#include <exception>

#include "app/editor/editor_app.h"
#include "app/editor/timeline.h"

namespace panoman::editor {

void timelinePanel(EditorState& s) {
  TimelineState& t = s.timeline;
  const bool open = t.openPanel;
  if (open) {
    ImGui::SetNextItemOpen(true);
    t.openPanel = false;
  }
  if (!ImGui::CollapsingHeader("Animation")) return;
  if (open) ImGui::SetScrollHereY(0.0f);  // a clip was loaded: bring its panel into view
  ImGui::PushID("animation");
  ImGui::InputText("clip (.bvh)", &t.clipPath);
  ImGui::SetNextItemWidth(90.0f);
  ImGui::InputDouble("fps", &t.clipFps, 0, 0, "%.0f");
  ImGui::SameLine();
  ImGui::SetNextItemWidth(90.0f);
  ImGui::InputTextWithHint("frames", "A:B", &t.clipFrames);
  if (ImGui::Button("Load clip"))
    guarded(s, [&] { loadClip(s, ClipRequest{t.clipPath, t.clipFps, t.clipFrames}); });
  const ClipStatus st = timelineStatus(s);
  if (st.source != ClipStatus::Source::None) {
    char label[96];
    std::snprintf(label, sizeof label, "%d / %d frames", st.done, st.total);
    ImGui::ProgressBar(
        st.total > 0 ? static_cast<float>(st.done) / static_cast<float>(st.total) : 0.0f,
        ImVec2(-1, 0), st.total > 0 ? label : "retargeting...");
    ImGui::TextWrapped("%s at %.0f fps%s", st.name.c_str(), st.fps, st.busy ? ", computing" : "");
    if (!st.error.empty())
      ImGui::TextColored(ImVec4(1.0f, 0.45f, 0.35f, 1.0f), "%s", st.error.c_str());
  }

  ImGui::Separator();
  ImGui::TextUnformatted("Keyframes");
  ImGui::SetNextItemWidth(110.0f);
  ImGui::InputDouble("time (s)", &t.keyTime_s, 0.1, 1.0, "%.2f");
  ImGui::SameLine();
  if (ImGui::Button("Add keyframe")) guarded(s, [&] { addKeyframe(s, t.keyTime_s); });
  int remove = -1;
  for (std::size_t i = 0; i < t.keyframes.size(); ++i) {
    ImGui::PushID(static_cast<int>(i));
    char name[48];
    std::snprintf(name, sizeof name, "%.2f s", t.keyframes[i].time_s);
    if (ImGui::Selectable(name, t.selectedKeyframe == static_cast<int>(i), 0, ImVec2(70, 0)))
      t.selectedKeyframe = static_cast<int>(i);
    ImGui::SameLine();
    if (ImGui::SmallButton("apply")) guarded(s, [&] { applyKeyframe(s, static_cast<int>(i)); });
    ImGui::SameLine();
    if (ImGui::SmallButton("move here"))
      guarded(s, [&] { retimeKeyframe(s, static_cast<int>(i), t.keyTime_s); });
    ImGui::SameLine();
    if (ImGui::SmallButton("delete")) remove = static_cast<int>(i);
    ImGui::PopID();
  }
  if (remove >= 0) guarded(s, [&] { removeKeyframe(s, remove); });
  ImGui::SetNextItemWidth(90.0f);
  ImGui::InputDouble("keyframe fps", &t.keyframeFps, 0, 0, "%.0f");
  if (ImGui::Button("Preview keyframes")) guarded(s, [&] { previewKeyframes(s); });
  if (st.source == ClipStatus::Source::Documents && t.previewedVersion != t.keyframesVersion) {
    ImGui::SameLine();
    ImGui::TextDisabled("(keyframes changed)");
  }

  ImGui::Separator();
  ImGui::TextUnformatted("Export");
  ImGui::InputText("animation", &t.animationPath);
  if (ImGui::Button("Export animation"))
    guarded(s, [&] {
      exportAnimation(s, t.animationPath);
      s.status = "exported " + t.animationPath;
    });
  ImGui::InputText("avatar", &t.rigPath);
  if (ImGui::Button("Export rigged avatar"))
    guarded(s, [&] {
      exportRiggedAvatar(s, t.rigPath);
      s.status = "exported " + t.rigPath;
    });
  ImGui::PopID();
}

void timelineBar(EditorState& s) {
  TimelineState& t = s.timeline;
  const ClipStatus st = timelineStatus(s);
  if (st.source == ClipStatus::Source::None) return;
  const float width = static_cast<float>(s.viewport_w) - 20.0f;
  ImGui::SetNextWindowPos(
      ImVec2(static_cast<float>(s.viewport_x) + 10.0f, static_cast<float>(s.window_h) - 10.0f),
      ImGuiCond_Always, ImVec2(0.0f, 1.0f));
  ImGui::SetNextWindowSize(ImVec2(width, 0));
  ImGui::SetNextWindowBgAlpha(0.6f);
  ImGui::Begin("##timeline", nullptr,
               ImGuiWindowFlags_NoDecoration | ImGuiWindowFlags_NoSavedSettings |
                   ImGuiWindowFlags_NoMove | ImGuiWindowFlags_AlwaysAutoResize);
  if (ImGui::Button(t.playing ? "Pause" : "Play")) guarded(s, [&] { playTimeline(s, !t.playing); });
  ImGui::SameLine();
  ImGui::Checkbox("Loop", &t.loop);
  ImGui::SameLine();
  if (ImGui::Button(t.showing ? "Stop (back to pose)" : "Show")) {
    if (t.showing)
      stopTimeline(s);
    else
      guarded(s, [&] { showTimelineFrame(s, t.frame); });
  }
  ImGui::SameLine();
  int frame = t.frame;
  ImGui::SetNextItemWidth(-1.0f);
  const int last = st.total > 0 ? st.total - 1 : 0;
  char format[96];
  std::snprintf(format, sizeof format, "frame %%d / %d  (%.2f s)%s", last,
                st.fps > 0 ? t.frame / st.fps : 0.0,
                t.showing && t.shownIsNearest ? "  not computed yet: nearest shown" : "");
  if (ImGui::SliderInt("##frame", &frame, 0, last, format)) {
    guarded(s, [&] { showTimelineFrame(s, frame); });
    t.playing = false;
  }
  // The keyframes' times as ticks under the slider.
  if (st.source == ClipStatus::Source::Documents && !t.keyframes.empty() && st.total > 1) {
    const ImVec2 p0 = ImGui::GetItemRectMin(), p1 = ImGui::GetItemRectMax();
    const double t0 = t.keyframes.front().time_s, span = (st.total - 1) / st.fps;
    for (const Keyframe& k : t.keyframes) {
      const float x = p0.x + static_cast<float>((k.time_s - t0) / span) * (p1.x - p0.x);
      ImGui::GetWindowDrawList()->AddTriangleFilled(ImVec2(x, p1.y), ImVec2(x - 4, p1.y + 6),
                                                    ImVec2(x + 4, p1.y + 6),
                                                    IM_COL32(255, 200, 60, 255));
    }
  }
  ImGui::End();
}

}  // namespace panoman::editor
