#pragma once
// A library of poses an artist applies with one click or blends towards: built-in poses (rest,
// T-pose, MakeHuman's tpose.bvh and benchmark.bvh, frames of the CMU clip 01_01.bvh and of
// Boxing_Toes.bvh — never the held-out 01_03.bvh —, poses made with the joints, the hand
// gestures per hand), user poses saved as JSON files in a folder, and beta presets (face
// expressions by name) that other parts of the program add.
//
// A pose preset holds joint angles in degrees in the joints' own frames (core/rig/joint_angles.h),
// not rotations in world axes, so it carries over to every identity: applied, each angle turns
// about that identity's axes. A preset names the joints it sets; a body preset names every joint
// but the fingers (those it does not move at 0), so applying it resets the body and keeps a hand
// gesture; a gesture names one hand's finger joints.
//
// Preset file (UTF-8 JSON, docs/formats.md):
//   {"format": "panoman-pose-preset", "version": 1, "name": "my pose", "category": "user",
//    "joints": {"elbow_l": [x, y, z], ...}, "thumbnail": "my-pose.png"}
// category and thumbnail optional (a thumbnail is a PNG file name in the same folder).

#include <Eigen/Core>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "core/model/face_labels.h"
#include "core/model/model.h"
#include "core/rig/joint_angles.h"
#include "core/rig/template_rig.h"

namespace panoman {

struct PosePreset {
  std::string name;      ///< unique in a library, non-empty, at most 200 bytes
  std::string category;  ///< "rest", "mocap", "body", "hand", "face", "user", ...
  std::map<std::string, Eigen::Vector3d> jointsDeg;  ///< angles (x, y, z) per joint it sets
  /// A beta preset instead (face expressions, core/model/face_labels.h): component weights
  /// added at the applied strength; empty name: none.
  BetaPreset betaPreset;
  bool isBeta() const { return !betaPreset.beta.empty(); }
  std::string thumbnail;  ///< PNG file name beside the preset file; empty: none
};

struct PoseLibrary {
  std::vector<PosePreset> presets;
  /// The preset called `name`, or nullptr.
  const PosePreset* find(const std::string& name) const;
};

struct BuiltinPoseOptions {
  std::string assetsDir;  ///< empty: defaultAssetsDir() (assets/makehuman/poses/*.bvh)
  std::string bvhDir = "/usr/share/assimp/models/BVH";  ///< 01_01.bvh, Boxing_Toes.bvh
  int framesPerClip = 12;                               ///< frames evenly spread over each clip
  /// The recorded poses (mocap frames, MakeHuman's BVH poses) toned where the template's
  /// skinning of them folds (core/rig/fold_free.h), as `animate` tones a clip.
  bool toneFolds = true;
};

/// The built-in presets on the template's skeleton (rig.skin.joints). A clip or BVH file that
/// is missing is left out (the library works without assimp's test models); a damaged one
/// throws Error naming it.
PoseLibrary builtinPoseLibrary(const TemplateRig& rig, const BuiltinPoseOptions& options = {});

/// Adds each beta preset (faceExpressionPresets, core/model/face_labels.h) as category "face",
/// replacing a preset of the same name.
void addBetaPresets(PoseLibrary& library, const std::vector<BetaPreset>& presets);

/// `current` moved towards the preset: each joint the preset names is turned from its current
/// rotation towards the preset's by `amount` in [0, 1] (quaternion slerp; 1 = the preset's).
/// Joints it does not name keep theirs. Joint names the skeleton lacks are ignored.
SkeletonPose applyPreset(const Joints& joints, const std::vector<JointAxes>& axes,
                         const PosePreset& preset, const SkeletonPose& current,
                         double amount = 1.0);
/// A preset of every joint of `pose` (angles in the joints' frames); the root is left out.
PosePreset presetFromPose(const std::string& name, const std::string& category,
                          const Joints& joints, const std::vector<JointAxes>& axes,
                          const SkeletonPose& pose);

/// Parses a preset file's text; `source` names it in errors. Throws Error with one line naming
/// `source` for text that is not JSON, another format or version, a missing or empty name, a
/// name of more than 200 bytes, an unknown key, a joint name not of the template skeleton, an
/// angle list that is not three finite numbers, or a thumbnail that is not a plain .png name.
PosePreset parsePosePreset(std::string_view text, const std::string& source);
/// The file's text of a joint preset (beta presets are not stored). Throws Error for a preset
/// parsePosePreset would refuse.
std::string posePresetText(const PosePreset& preset);

/// Where user poses live: $PANOMAN_POSES if set, else $HOME/.local/share/panoman/poses.
std::string userPoseFolder();
/// The file of a user pose called `name` in `folder`: the name with every character other than
/// letters, digits, '-' and '_' replaced by '_', then ".json".
std::string userPosePath(const std::string& folder, const std::string& name);
/// Writes the preset atomically to userPosePath(folder, preset.name), creating the folder.
/// Returns the path. Throws Error naming the file if it cannot be written.
std::string saveUserPose(const std::string& folder, const PosePreset& preset);
/// Adds every *.json of `folder` (sorted by file name; a missing folder adds nothing), each as
/// category "user", replacing presets of the same name. Throws Error naming a damaged file.
void addUserPoses(PoseLibrary& library, const std::string& folder);

}  // namespace panoman
