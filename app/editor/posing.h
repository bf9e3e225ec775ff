#pragma once
// Posing by joints in the editor (issue 19), GL-free: the skeleton shown over the mesh, the
// selected joint, its angles within the joint's limits, the pose library and mirroring. Every
// edit goes through the document (EditorDoc::jointsDeg) and the undo stack; the mesh worker
// poses the body from the angles (app/editor/mesh_worker.h, core/solve/joint_pose.h).
//
// Angles are in degrees in each joint's own frame (core/rig/joint_angles.h): x flexion, y twist
// along the bone, z sideways. On the right side y and z are negated, so the same three numbers
// on a left joint and its right partner give mirror-image poses. Mirroring a pose by joints is
// therefore exact in the angles: a left / right pair swap their angles, and a joint on the
// midline (its x axis the body's left-right axis) keeps x and negates y and z, since reflecting
// through x = 0 keeps a rotation about x and reverses those about axes in the plane x = 0
// (M Rx(a) M = Rx(a), M Ry(a) M = Ry(-a), M Rz(a) M = Rz(-a), M = diag(-1, 1, 1)). Mirroring
// twice gives the angles back exactly. A pose by beta alone is mirrored through the components
// (BetaMirror, core/solve/pose_mirror.h).
#include <Eigen/Core>
#include <array>
#include <map>
#include <string>
#include <vector>

#include "app/editor/editor_app.h"

namespace panoman::editor {

/// Sets up the skeleton of a freshly opened model (s.skeleton, s.jointLimits, s.jointMirror) and
/// starts loading the rig and the pose library on a thread (taken in by takePosing). A model
/// without joints, or not on the template, has no skeleton: the joint controls stay hidden.
void startPosing(EditorState& s);
/// Takes the rig and the pose library in once loaded (and hands the rig to the worker);
/// `wait`: blocks until then. Returns whether they arrived in this call.
bool takePosing(EditorState& s, bool wait = false);
/// Whether joint edits can be posed now (the rig is loaded).
bool canPoseJoints(const EditorState& s);
/// Where the skeleton is drawn: the posed joints of a pose by joints, else the regressed joints
/// of the current mesh (the model's joint regressor on s.V). Called when a mesh arrives.
void updateSkeletonJoints(EditorState& s, const Points& posedJoints);

/// The index of joint `name`; throws Error naming it when the model has no such joint.
int jointIndex(const EditorState& s, const std::string& name);
/// The angles of joint j in the document (zero when it is not named there).
Eigen::Vector3d jointAngles(const EditorState& s, int j);
/// Sets joint j's angles (clamped to its limits; with s.symmetric its partner's too, mirrored).
/// `inProgress`: a drag goes on (the worker drafts; no undo step yet); else the edit ends (one
/// undo step, the refined pose).
void setJointAngles(EditorState& s, int j, const Eigen::Vector3d& degrees, bool inProgress);
/// Ends a drag of setJointAngles(..., true): one undo step, the refined pose.
void endJointEdit(EditorState& s);
/// Joint j back at rest (with s.symmetric its partner too) / every joint: one undo step each.
/// Resetting every joint ends the pose by joints (the beta sliders pose the body again).
void resetJoint(EditorState& s, int j);
void resetAllJoints(EditorState& s);
/// The joint drawn within 9 pixels of viewport pixel (x, y), nearest the eye; -1 for none.
int pickJoint(const EditorState& s, double x_px, double y_px);

/// The IK handle `name` (core/solve/ik_handle.h: hand_l, hand_r, foot_l, foot_r, head, pelvis):
/// its index into s.ikHandles; throws Error naming it when there is none.
int ikHandleIndex(const EditorState& s, const std::string& name);
/// Where IK handle k is drawn (its joint on the drawn skeleton, m).
Eigen::Vector3d ikHandlePosition(const EditorState& s, int k);
/// The IK handle drawn within 12 pixels of viewport pixel (x, y), nearest the eye; -1 for none.
int pickIkHandle(const EditorState& s, double x_px, double y_px);
/// A drag of IK handle k: begin (the pose it starts from is kept), move its joint to `target`
/// (m; the chain's angles and, for the pelvis, the root's offset follow; with s.keepFeet both
/// feet stay where they were when the drag began, unless the dragged handle is a foot; with
/// s.symmetric a hand or foot's partner chain takes the mirrored angles; the worker drafts),
/// end (one undo step, the refined pose). Throws Error without a rig or for a bad index.
void beginIkDrag(EditorState& s, int k);
void dragIkTo(EditorState& s, const Eigen::Vector3d& target);
void endIkDrag(EditorState& s);

/// The rotation gizmo of joint j: three rings about the axes its angles turn about at the
/// current pose (joint_angles.h: R = A Rx(x) Rz(z) Ry(y) A^T, so x turns about the parent's
/// A x, z about that turned by x, y about the bone turned by x and z), centred on the drawn joint,
/// each `segments` points (m). Ring k dragged changes angle k by the angle swept about the axis.
struct JointGizmo {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  std::array<Eigen::Vector3d, 3> axes;                ///< unit, world
  std::array<std::vector<Eigen::Vector3d>, 3> rings;  ///< x, y, z
};
/// Throws Error for a joint out of range.
JointGizmo jointGizmo(const EditorState& s, int j, int segments = 48);
/// The ring of the selected joint's gizmo within 8 pixels of viewport pixel (x, y), -1: none.
int pickGizmoRing(const EditorState& s, double x_px, double y_px);
/// A drag of ring `ring` of the selected joint's gizmo from pixel (x, y): each move turns that
/// angle by the angle the mouse sweeps about the joint on screen (signed by whether the axis
/// faces the eye), within the limits; the draft follows, the release refines (one undo step).
void beginGizmoDrag(EditorState& s, int ring, double x_px, double y_px);
void dragGizmoTo(EditorState& s, double x_px, double y_px);
void endGizmoDrag(EditorState& s);

/// The bone under viewport pixel (x, y): the joint that carries most of the skin weight of the
/// body's vertex there (the rig's artist weights), -1 when the pixel misses the body or the rig
/// has not loaded. Eyes and jaw are the head's (the skin weights give them none).
int pickBone(const EditorState& s, double x_px, double y_px);

/// Turns the joints the preset `name` names towards it by `amount` in [0, 1] (1: its angles
/// exactly; core/solve/pose_library.h applyPreset); one undo step. Throws Error for an unknown
/// preset or an amount outside [0, 1].
void applyPosePreset(EditorState& s, const std::string& name, double amount);

/// "pose": the mirror image of the whole pose; "left_to_right" / "right_to_left": one side's
/// joints mirrored onto the other's (the midline keeps its own). One undo step. A pose of beta
/// alone is mirrored through the components ("pose" only). Throws Error for another mode.
void mirrorPose(EditorState& s, const std::string& mode);
/// The angle map mirrored (header): pairs swapped, midline joints (x, -y, -z).
std::map<std::string, Eigen::Vector3d> mirroredAngles(
    const std::map<std::string, Eigen::Vector3d>& degrees, const std::vector<std::string>& names);

/// Saves the current joint angles as a user pose `name` in s.poseFolder, with a thumbnail of the
/// current mesh seen from the camera's side (a PNG beside it, core/io/mesh_image.h), and adds it
/// to the library. Returns the pose file. Throws Error for an empty name, no pose by joints, or
/// a file that cannot be written.
std::string savePoseToLibrary(EditorState& s, const std::string& name);

}  // namespace panoman::editor
