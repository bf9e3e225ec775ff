#pragma once
// The editor's timeline (issue 20, item 2), GL-free: a BVH clip's frames or the keyframed
// animation, computed in the background (clip_player.h), scrubbed and played in the viewport;
// the keyframes; the animation and rigged-avatar exports; the script actions that drive them.
//
// While the timeline shows a frame (`showing`), the viewport draws that frame's mesh and the
// document's own mesh (what the worker keeps computing for the sliders) waits in docV / docN;
// Stop ("back to pose") draws the document's mesh again. A frame not computed yet shows the
// nearest computed one, and the panel says so.
#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "app/editor/clip_player.h"
#include "app/editor/keyframes.h"
#include "core/geometry/mesh.h"

namespace panoman::editor {

struct EditorState;

struct TimelineState {
  std::unique_ptr<ClipPlayer> player;  ///< created with the first clip or keyframe preview

  // The panel's fields.
  std::string clipPath = "/usr/share/assimp/models/BVH/01_01.bvh";
  double clipFps = 30;
  std::string clipFrames;  ///< "A:B" or empty
  std::string animationPath = "animation.glb", rigPath = "avatar.glb";
  double keyframeFps = 30;  ///< the keyframed animation's sampling rate
  double keyTime_s = 0;     ///< the time field of "Add keyframe"

  // Playback.
  bool showing = false;  ///< the viewport draws the timeline's frame
  bool playing = false;
  bool loop = true;
  int frame = 0;           ///< the frame asked for (slider)
  double playClock_s = 0;  ///< playback time since frame 0
  double lastTick_s = -1;
  // What is drawn.
  int shownFrame = -1;  ///< the frame whose mesh is in EditorState::V (-1: none)
  std::uint64_t shownGeneration = 0;
  bool shownIsNearest = false;  ///< the asked frame is not computed: a neighbour is shown
  Points docV, docN;            ///< the document's mesh while a frame is shown

  // Keyframes.
  std::vector<Keyframe> keyframes;
  int selectedKeyframe = -1;
  std::uint64_t keyframesVersion = 0;  ///< bumps at every keyframe change
  std::uint64_t previewedVersion = 0;  ///< the version the player computes (documents)

  bool openPanel = false;  ///< open the Animation panel on the next frame (a clip was loaded)

  // Counters for the script's --stats (frames whose mesh changed on screen during play).
  int playedFramesShown = 0;
};

/// Loads a clip onto the timeline and shows its first frame (computed in the background).
/// Throws Error with one line naming the file (see ClipPlayer::loadClip).
void loadClip(EditorState& s, const ClipRequest& request);
/// Computes the keyframed animation at tl.keyframeFps (the in-between documents) and shows it.
/// Throws Error without keyframes.
void previewKeyframes(EditorState& s);
/// Shows frame `index` (clamped to the source's frames); enters the timeline view.
void showTimelineFrame(EditorState& s, int index);
void playTimeline(EditorState& s, bool play);
/// Leaves the timeline: the viewport draws the document's mesh again.
void stopTimeline(EditorState& s);
/// The status of the timeline's source (none without a player).
ClipStatus timelineStatus(const EditorState& s);
/// Whether the timeline needs frames drawn continuously (playing, or frames being computed).
bool timelineBusy(const EditorState& s);
/// Once per UI frame after takeResult (`arrived`: a document mesh came in): restarts the clip
/// when the committed alpha changed, advances playback, and puts the frame to show into s.V.
void updateTimeline(EditorState& s, bool arrived, double now_s);

/// The current document as a keyframe at `time_s` (replacing one there); returns its index.
int addKeyframe(EditorState& s, double time_s);
void removeKeyframe(EditorState& s, int index);
void retimeKeyframe(EditorState& s, int index, double time_s);
/// Makes keyframe `index`'s document the current one (one undo step).
void applyKeyframe(EditorState& s, int index);

/// Writes the timeline's source (the clip, or the previewed keyframes) as a glTF animation with
/// the writer `panoman animate` uses, atomically. Throws Error naming the file.
void exportAnimation(const EditorState& s, const std::string& path);
/// The rigged avatar of the current alpha (core/solve/rig_export.h, as `panoman export-rig`
/// without components or correctives), atomically. Throws Error naming the file.
void exportRiggedAvatar(EditorState& s, const std::string& path);

/// The ImGui panels (timeline_panel.cpp, in the program only): the "Animation" section of the
/// side panel (clip, keyframes, exports) and the timeline bar along the viewport's bottom.
void timelinePanel(EditorState& s);
void timelineBar(EditorState& s);

/// The timeline's script actions (editor_script.h; docs/formats.md "editor scripts"):
///   {"load_clip": FILE.bvh, "fps": 30, "frames": "A:B"}   fps and frames optional
///   {"wait_clip": timeout_s}          until every frame is computed (Error after the timeout)
///   {"frame": index}                  show a frame (an integer; {"frame": true} frames the view)
///   {"play": seconds}                 play for that long (wall time), then pause
///   {"keyframe": time_s}              the current document as a keyframe
///   {"export_animation": FILE.glb, "source": "clip" | "keyframes"}   waits for the frames first
///   {"export_rig": FILE.glb}
/// and what --stats adds: playback_fps (frames whose mesh changed on screen per second of play),
/// scrub_s (a "frame" action to that frame's mesh uploaded, for a computed frame), the clip's
/// background rate.
class TimelineScript {
 public:
  /// Whether `verb` (with its arguments) is one of the actions above.
  static bool handles(const std::string& verb, const nlohmann::json& args);
  /// Starts an action; returns whether it is already done. Throws Error.
  bool start(EditorState& s, const std::string& verb, const nlohmann::json& args, double now_s);
  /// Once a UI frame while an action runs; returns whether it is done. Throws Error.
  bool step(EditorState& s, double now_s);
  /// The figures for --stats (empty when no timeline action measured anything).
  nlohmann::json stats() const;

 private:
  std::string verb_;
  nlohmann::json args_;
  double started_s_ = 0, timeout_s_ = 0;
  int playedAtStart_ = 0, renderFrames_ = 0;
  std::vector<double> playbackFps_, renderFps_, scrub_s_;
  std::vector<double> clipFramesPerSecond_, clipPrepare_s_;
  std::vector<int> clipFrames_;
};

}  // namespace panoman::editor
