#pragma once
// Scripted editor sessions (`panoman-editor --script S.json`), GL-free parsing and checking.
// The format (README "Scripting the editor"):
//   {"window": [width, height],            optional, default [1280, 800]
//    "actions": [ACTION, ...]}             optional; {} just renders the default view
// Each ACTION is an object whose first key names it:
//   {"set": "alpha.0" | "beta.body.ra.3", "value": v}        set a slider (one undo step)
//   {"slider": NAME, "to": v, "frames": n}                    drag a slider to v over n frames
//   {"pin": vertex}                                           pin a vertex where it is
//   {"pin_at": [x_px, y_px]}                                  pin the vertex under a pixel
//   {"drag": vertex, "to": [x, y, z], "frames": n}            drag a (pinned) vertex to a point
//   {"unpin": vertex} | {"clear_handles": true}
//   {"undo": n} | {"redo": n}
//   {"reset": "all" | "shape" | "body" | "face" | "hand"}
//   {"random_shape": seed}
//   {"view": "front" | "side" | "top"} | {"frame": true} | {"orbit": [dx_px, dy_px]} |
//   {"zoom": steps}
//   {"wireframe": bool} | {"grid": bool}
//   {"inspect": "body.rl.3" | null}                           component inspector
//   {"save": FILE.json} | {"load": FILE.json}                 pose / session
//   {"export": FILE.glb | FILE.obj}                           the current mesh
//   {"export_morphs": FILE.glb, "components": [NAME, ...], "poses": [FILE.json, ...]}
//   {"screenshot": FILE.png}
//   {"wait": frames}
//   {"rotate_joint": JOINT, "angles": [x, y, z], "drag": bool, "frames": n}
//                       set a joint's angles (degrees, its frame); with "drag": true over n
//                       frames (default 30) as a slider drag, the refined pose on release
//   {"ik": HANDLE, "to": [x, y, z] | "by": [dx, dy, dz], "frames": n}
//                       drag an IK handle (hand_l, hand_r, foot_l, foot_r, head, pelvis) to a
//                       point or by an offset (m) over n frames (default 30), refined on release
//   {"select_joint": JOINT | null}
//   {"preset": NAME, "amount": a}                             apply / blend a library pose
//   {"mirror": "pose" | "left_to_right" | "right_to_left"}
//   {"symmetric": bool}
//   {"skeleton": bool, "xray": bool}                          skeleton shown; X-ray optional
//   {"save_pose": NAME}                       the current pose into the user pose library
// After every action but "slider", "drag", "ik" and a dragged "rotate_joint" the script waits
// until the mesh is up to date; during those it runs frame by frame, as a mouse drag does.
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace panoman::editor {

struct ScriptAction {
  std::string verb;      ///< the action's first key
  nlohmann::json args;   ///< the whole object
  int index = 0;         ///< position in "actions", for messages
};

struct EditorScript {
  int width_px = 1280, height_px = 800;
  std::vector<ScriptAction> actions;
};

/// Parses and checks a script file: JSON, known verbs, argument types and ranges that do not
/// need the model (parameter names and vertex indices are checked when the action runs).
/// Throws Error with one line naming `path` and the action at fault.
EditorScript readEditorScript(const std::string& path);
EditorScript parseEditorScript(const std::string& text, const std::string& path);

}  // namespace panoman::editor
