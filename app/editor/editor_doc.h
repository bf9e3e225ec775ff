#pragma once
// What the user edits in the editor, GL-free: the parameters and the handles (the "document"),
// with undo / redo by snapshots. Every slider and handle change is one undo step, committed when
// the change ends (a slider released, a handle dropped).
#include <Eigen/Core>
#include <cstddef>
#include <deque>
#include <map>
#include <string>
#include <vector>

#include "core/model/model.h"

namespace panoman::editor {

/// A handle: `vertex` is held at `target` (m). A newly pinned vertex's target is where it was.
struct EditorHandle {
  int vertex = 0;
  Eigen::Vector3d target = Eigen::Vector3d::Zero();
};

/// The edited state: shape alpha (10), motion beta (every group, both kinds), handles, and the
/// joint angles.
struct EditorDoc {
  ModelParams params;
  std::vector<EditorHandle> handles;
  /// Angles (x, y, z) in degrees in each joint's own frame (core/rig/joint_angles.h), by joint
  /// name; a joint not named is at rest. Empty: the body is not posed by joints (its pose is
  /// the beta sliders'); otherwise the mesh is posed by them (core/solve/joint_pose.h) and the
  /// body's beta comes from the rotations.
  std::map<std::string, Eigen::Vector3d> jointsDeg;
  /// The root's translation (m) of a pose by joints, as the pelvis's IK handle moves it
  /// (core/solve/ik_handle.h); ignored while jointsDeg is empty.
  Eigen::Vector3d rootOffset_m = Eigen::Vector3d::Zero();
};

bool sameParams(const ModelParams& a, const ModelParams& b);
bool operator==(const EditorDoc& a, const EditorDoc& b);

/// The document of a freshly loaded model: neutralParams, no handles.
EditorDoc neutralDoc(const PanoManModel& model);

/// A parameter by name, as `panoman fit` targets spell them: "alpha.I" or "beta.GROUP.KIND.I".
/// Throws Error naming the parameter when it does not exist in `model`.
double& paramRef(ModelParams& params, const PanoManModel& model, const std::string& name);

/// Undo / redo history of documents. The current document is the top of the undo side.
class UndoStack {
 public:
  explicit UndoStack(std::size_t limit = 1000) : limit_(limit) {}
  /// Forgets the history; `doc` becomes the only state.
  void reset(const EditorDoc& doc);
  /// Records `doc` as a new step if it differs from the current one (then clears redo).
  /// Returns whether a step was recorded.
  bool commit(const EditorDoc& doc);
  /// Steps back / forward; returns false (doc untouched) when there is nothing to undo / redo.
  bool undo(EditorDoc& doc);
  bool redo(EditorDoc& doc);
  bool canUndo() const { return undo_.size() > 1; }
  bool canRedo() const { return !redo_.empty(); }
  const EditorDoc& current() const { return undo_.back(); }
  std::size_t undoSteps() const { return undo_.empty() ? 0 : undo_.size() - 1; }

 private:
  std::size_t limit_;
  std::deque<EditorDoc> undo_;
  std::vector<EditorDoc> redo_;
};

}  // namespace panoman::editor
