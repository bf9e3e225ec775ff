#pragma once
// Pose / session files of the editor (JSON; DESIGN.md §4), GL-free:
//   {"format": "panoman-pose", "version": 1,
//    "alpha": [10 numbers],
//    "beta": {"body": {"rl": [K], "ra": [K]}, "face": {...}, "hand": {...}},
//    "handles": [{"vertex": i, "target": [x, y, z]}, ...],
//    "joints": {"elbow_l": [x, y, z], ...},   degrees in the joints' frames (posed by joints)
//    "camera": {"target": [x, y, z], "distance_m": d, "yaw_rad": y, "pitch_rad": p,
//               "fov_y_rad": f},
//    "keyframes": [{"time_s": t, "pose": {"alpha", "beta", "handles"}}, ...]}
// "handles", "joints", "camera" and "keyframes" may be absent (no handles; the camera is left as
// it is). Written atomically (core/io/atomic_file.h).
#include <optional>
#include <string>

#include "app/editor/editor_doc.h"
#include "app/editor/keyframes.h"
#include "render/camera.h"

namespace panoman::editor {

struct SessionFile {
  EditorDoc doc;
  std::optional<render::OrbitCamera> camera;
  std::vector<Keyframe> keyframes;  ///< the timeline's, sorted by time (issue 20)
};

/// Writes `session` to `path` atomically. Throws Error naming `path` when it cannot be written.
void saveSession(const std::string& path, const SessionFile& session, const PanoManModel& model);

/// Reads a file saveSession wrote, for `model`: beta sizes must match K_g, vertices be in range,
/// every number finite. Throws Error with one line naming `path` and the entry at fault.
SessionFile loadSession(const std::string& path, const PanoManModel& model);

/// loadSession on the file's text already in memory; `path` names it in errors.
SessionFile parseSession(const std::string& text, const std::string& path,
                         const PanoManModel& model);

}  // namespace panoman::editor
