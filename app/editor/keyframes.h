#pragma once
// Keyframes of the editor's timeline (issue 20, item 2), GL-free: documents (alpha, beta,
// handles, joints) at times, and the documents in between.
//
// Between two keyframes the document is interpolated linearly in time: alpha and every beta
// linearly (the model's parameters are a linear space; g(alpha, beta) of Eq. 3-5 then makes the
// in-between mesh, so it is PanoMan's own body at every time, not a blend of two meshes); a
// handle on the same vertex in both keyframes has its target interpolated linearly; a handle in
// only one of them is kept while that keyframe is the nearer of the two. Two poses by joints
// interpolate each joint's three angles linearly in its own frame (as an animator's Euler curves
// do; a joint named in one keyframe only is at rest in the other) and the root's offset; between
// a pose by joints and one by beta the nearer keyframe's pose is kept. Before the first
// keyframe and after the last the document is that keyframe's.
#include <vector>

#include "app/editor/editor_doc.h"

namespace panoman::editor {

struct Keyframe {
  double time_s = 0;
  EditorDoc doc;
};

/// Keyframes closer than this (s) are at the same time: adding one there replaces it.
inline constexpr double kKeyframeTimeEpsilon_s = 1e-6;

/// Adds `key` to `keys` (kept sorted by time), replacing a keyframe at the same time. Returns
/// its index. Throws Error for a time that is negative or not finite.
int insertKeyframe(std::vector<Keyframe>& keys, Keyframe key);
/// Moves keyframe `index` to `time_s` (replacing one already there); returns its new index.
/// Throws Error for an index out of range or a bad time.
int moveKeyframe(std::vector<Keyframe>& keys, int index, double time_s);
/// Throws Error for an index out of range.
void deleteKeyframe(std::vector<Keyframe>& keys, int index);

/// The document at `time_s` (see the top). `keys` sorted by time, not empty (else Error), all
/// of one model (the same beta sizes).
EditorDoc interpolateKeyframes(const std::vector<Keyframe>& keys, double time_s);

/// The documents at the first keyframe's time + k / fps, for every k up to the last keyframe
/// (at least one). Throws Error for no keyframes or an fps that is not positive and finite.
std::vector<EditorDoc> sampleKeyframes(const std::vector<Keyframe>& keys, double fps);

}  // namespace panoman::editor
