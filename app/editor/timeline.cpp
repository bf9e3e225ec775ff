#include "app/editor/timeline.h"

#include <algorithm>
#include <cmath>

#include "app/editor/editor_app.h"
#include "core/base/error.h"
#include "core/io/gltf_io.h"
#include "core/rig/eyes.h"
#include "core/solve/rig_export.h"

namespace panoman::editor {

namespace {

ClipPlayer& player(EditorState& s) {
  if (!s.model) throw Error("no model loaded");
  if (!s.timeline.player) s.timeline.player = std::make_unique<ClipPlayer>(*s.model);
  return *s.timeline.player;
}

void enterTimeline(EditorState& s) {
  TimelineState& t = s.timeline;
  if (!t.showing) {
    t.docV = s.V;
    t.docN = s.N;
    t.showing = true;
  }
  t.shownFrame = -1;
  t.openPanel = true;
}

}  // namespace

void loadClip(EditorState& s, const ClipRequest& request) {
  player(s).loadClip(request, s.history.current().params.alpha);
  s.timeline.playing = false;
  s.timeline.frame = 0;
  s.timeline.playClock_s = 0;
  enterTimeline(s);
  s.status = "computing the frames of " + request.path;
}

void previewKeyframes(EditorState& s) {
  TimelineState& t = s.timeline;
  if (t.keyframes.empty()) throw Error("no keyframes: add one with \"Add keyframe\" first");
  player(s).loadDocuments(sampleKeyframes(t.keyframes, t.keyframeFps), t.keyframeFps);
  t.previewedVersion = t.keyframesVersion;
  t.playing = false;
  t.frame = 0;
  t.playClock_s = 0;
  enterTimeline(s);
}

ClipStatus timelineStatus(const EditorState& s) {
  return s.timeline.player ? s.timeline.player->status() : ClipStatus{};
}

void showTimelineFrame(EditorState& s, int index) {
  const ClipStatus st = timelineStatus(s);
  if (st.source == ClipStatus::Source::None) throw Error("no clip or keyframes on the timeline");
  if (!s.timeline.showing) enterTimeline(s);
  s.timeline.frame = std::clamp(index, 0, std::max(0, st.total - 1));
  s.timeline.playClock_s = st.fps > 0 ? s.timeline.frame / st.fps : 0;
}

void playTimeline(EditorState& s, bool play) {
  if (play && timelineStatus(s).source == ClipStatus::Source::None)
    throw Error("no clip or keyframes on the timeline to play");
  if (play && !s.timeline.showing) enterTimeline(s);
  s.timeline.playing = play;
  s.timeline.lastTick_s = -1;
}

void stopTimeline(EditorState& s) {
  TimelineState& t = s.timeline;
  t.playing = false;
  if (!t.showing) return;
  t.showing = false;
  t.shownFrame = -1;
  if (t.docV.rows() > 0) {
    s.V = std::move(t.docV);
    s.N = std::move(t.docN);
    s.meshDirty = true;
  }
  t.docV = Points();
  t.docN = Points();
}

bool timelineBusy(const EditorState& s) {
  return s.timeline.playing || (s.timeline.player && timelineStatus(s).busy);
}

void updateTimeline(EditorState& s, bool arrived, double now_s) {
  TimelineState& t = s.timeline;
  if (!t.player || !s.model) return;
  // A new committed shape: the clip's frames again (documents carry their own alpha).
  if (t.player->status().source == ClipStatus::Source::Clip && !s.docDirty)
    t.player->setAlpha(s.history.current().params.alpha);
  const ClipStatus st = t.player->status();
  if (!t.showing) return;
  if (arrived) {
    // takeResult put the document's new mesh in s.V: keep it for Stop, draw the frame again.
    t.docV = s.V;
    t.docN = s.N;
    t.shownFrame = -1;
  }
  if (t.playing && st.total > 0 && st.fps > 0) {
    if (t.lastTick_s >= 0) t.playClock_s += now_s - t.lastTick_s;
    t.lastTick_s = now_s;
    int k = static_cast<int>(std::floor(t.playClock_s * st.fps + 1e-9));
    if (k >= st.total) {
      if (t.loop) {
        t.playClock_s = std::fmod(t.playClock_s, st.total / st.fps);
        k = std::clamp(static_cast<int>(std::floor(t.playClock_s * st.fps)), 0, st.total - 1);
      } else {
        k = st.total - 1;
        t.playing = false;
      }
    }
    t.frame = k;
  }
  t.frame = std::clamp(t.frame, 0, std::max(0, st.total - 1));
  const int k = t.player->nearestComputed(t.frame);
  if (k < 0) return;  // nothing computed yet: the document's mesh stays
  if (k == t.shownFrame && st.generation == t.shownGeneration) return;
  const std::shared_ptr<const Points> mesh = t.player->frame(k);
  if (!mesh || mesh->rows() != s.model->numVertices()) return;
  s.V = *mesh;
  s.N = Points();
  s.meshDirty = true;
  if (t.playing) ++t.playedFramesShown;
  t.shownFrame = k;
  t.shownGeneration = st.generation;
  t.shownIsNearest = k != t.frame;
}

int addKeyframe(EditorState& s, double time_s) {
  TimelineState& t = s.timeline;
  const int i = insertKeyframe(t.keyframes, Keyframe{time_s, s.history.current()});
  t.selectedKeyframe = i;
  ++t.keyframesVersion;
  return i;
}

void removeKeyframe(EditorState& s, int index) {
  deleteKeyframe(s.timeline.keyframes, index);
  s.timeline.selectedKeyframe = -1;
  ++s.timeline.keyframesVersion;
}

void retimeKeyframe(EditorState& s, int index, double time_s) {
  s.timeline.selectedKeyframe = moveKeyframe(s.timeline.keyframes, index, time_s);
  ++s.timeline.keyframesVersion;
}

void applyKeyframe(EditorState& s, int index) {
  if (index < 0 || static_cast<std::size_t>(index) >= s.timeline.keyframes.size())
    throw Error("no keyframe " + std::to_string(index));
  s.doc = s.timeline.keyframes[static_cast<std::size_t>(index)].doc;
  s.activeHandle = -1;
  s.refineNext = true;
  changed(s);
  commit(s);
}

void exportAnimation(const EditorState& s, const std::string& path) {
  if (!s.model || !s.timeline.player) throw Error(path + ": no clip or keyframes to export");
  Points rest;
  // As animate writes it: the UVs and the eyes, keyed with the body (animationGlb).
  const GlbOptions glb =
      s.timeline.player->animation(path, rest, s.dressing ? &*s.dressing : nullptr);
  writeGlb(path, rest, s.model->faces, glb);
}

void exportRiggedAvatar(EditorState& s, const std::string& path) {
  if (!s.model) throw Error(path + ": no model loaded");
  // The template rig is the player's (built once, shared with the clips' posing).
  const std::shared_ptr<const TemplateRig> rig = player(s).rig();
  const Eigen::VectorXd& alpha = s.history.current().params.alpha;
  const RiggedAvatar avatar = makeRiggedAvatar(*s.model, alpha, rig->skin.weights, {});
  // As export-rig writes it: the skin, the UVs and the eyes, each eye on its joint.
  GlbOptions glb;
  glb.skin = avatar.skin;
  glb.bodyExtrasJson = avatar.extrasJson;
  if (s.dressing) {
    glb.uv = s.dressing->uv;
    GlbPart eyes = eyePart(*s.dressing, avatar.rest);
    const int eyeL = rig->skeleton.index("eye_l"), eyeR = rig->skeleton.index("eye_r");
    for (int side : s.dressing->eyes.side) eyes.skinJoint.push_back(side == 0 ? eyeL : eyeR);
    glb.parts.push_back(std::move(eyes));
  }
  writeGlb(path, avatar.rest, avatar.F, glb);
}

}  // namespace panoman::editor

namespace panoman::editor {

namespace {

double number(const nlohmann::json& j, const char* key, double fallback) {
  return j.contains(key) ? j[key].get<double>() : fallback;
}

}  // namespace

bool TimelineScript::handles(const std::string& verb, const nlohmann::json& args) {
  if (verb == "frame") return args["frame"].is_number_integer();
  return verb == "load_clip" || verb == "wait_clip" || verb == "play" || verb == "keyframe" ||
         verb == "export_animation" || verb == "export_rig";
}

bool TimelineScript::start(EditorState& s, const std::string& verb, const nlohmann::json& args,
                           double now_s) {
  verb_ = verb;
  args_ = args;
  started_s_ = now_s;
  if (verb == "load_clip") {
    loadClip(s, ClipRequest{args["load_clip"].get<std::string>(), number(args, "fps", 30),
                            args.value("frames", std::string())});
    return true;
  }
  if (verb == "wait_clip") {
    timeout_s_ = args["wait_clip"].get<double>();
    if (timelineStatus(s).source == ClipStatus::Source::None)
      throw Error("no clip or keyframes on the timeline to wait for");
    return step(s, now_s);
  }
  if (verb == "frame") {
    showTimelineFrame(s, args["frame"].get<int>());
    updateTimeline(s, false, now_s);  // the frame's mesh goes up with this UI frame
    return false;
  }
  if (verb == "play") {
    timeout_s_ = args["play"].get<double>();
    playTimeline(s, true);
    updateTimeline(s, false, now_s);
    playedAtStart_ = s.timeline.playedFramesShown;
    renderFrames_ = 0;
    return false;
  }
  if (verb == "keyframe") {
    addKeyframe(s, args["keyframe"].get<double>());
    return true;
  }
  if (verb == "export_animation") {
    timeout_s_ = 600;
    const std::string source = args.value("source", std::string());
    const ClipStatus st = timelineStatus(s);
    if (source == "keyframes" && (st.source != ClipStatus::Source::Documents ||
                                  s.timeline.previewedVersion != s.timeline.keyframesVersion)) {
      previewKeyframes(s);
    } else if (source == "clip" && st.source != ClipStatus::Source::Clip) {
      throw Error("no clip on the timeline to export");
    }
    return step(s, now_s);
  }
  if (verb == "export_rig") {
    exportRiggedAvatar(s, args["export_rig"].get<std::string>());
    return true;
  }
  throw Error("not a timeline action: " + verb);
}

bool TimelineScript::step(EditorState& s, double now_s) {
  const double elapsed = now_s - started_s_;
  if (verb_ == "wait_clip" || verb_ == "export_animation") {
    const ClipStatus st = timelineStatus(s);
    if (!st.error.empty()) throw Error(st.error);
    if (st.busy) {
      if (elapsed > timeout_s_)
        throw Error(std::to_string(st.done) + " of " + std::to_string(st.total) +
                    " frames computed after " + std::to_string(static_cast<int>(elapsed)) + " s");
      return false;
    }
    if (verb_ == "wait_clip") {
      clipFrames_.push_back(st.total);
      clipFramesPerSecond_.push_back(st.framesPerSecond);
      clipPrepare_s_.push_back(st.prepare_s);
    }
    if (verb_ == "export_animation")
      exportAnimation(s, args_["export_animation"].get<std::string>());
    return true;
  }
  if (verb_ == "frame") {
    const TimelineState& t = s.timeline;
    if (t.shownFrame < 0 || s.meshDirty) {
      if (elapsed > 60) throw Error("the frame did not show within 60 s");
      return false;
    }
    // Timed only for a frame that was computed: the time to draw it, not to compute it.
    if (!t.shownIsNearest) scrub_s_.push_back(elapsed);
    return true;
  }
  if (verb_ == "play") {
    ++renderFrames_;
    if (elapsed < timeout_s_) return false;
    playTimeline(s, false);
    playbackFps_.push_back((s.timeline.playedFramesShown - playedAtStart_) / elapsed);
    renderFps_.push_back(renderFrames_ / elapsed);
    return true;
  }
  return true;
}

nlohmann::json TimelineScript::stats() const {
  nlohmann::json j = nlohmann::json::object();
  const auto put = [&](const char* key, const auto& values) {
    if (values.empty()) return;
    j[key] = values.back();  // the last action's; every action's when there are several
    if (values.size() > 1) j[std::string(key) + "_all"] = values;
  };
  put("playback_fps", playbackFps_);
  put("playback_render_fps", renderFps_);
  put("scrub_s", scrub_s_);
  put("clip_frames", clipFrames_);
  put("clip_frames_per_s", clipFramesPerSecond_);
  put("clip_prepare_s", clipPrepare_s_);
  return j;
}

}  // namespace panoman::editor
