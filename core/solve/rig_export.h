#pragma once
// The rigged avatar (issue 20, item 3): one identity of the model as a skinned mesh an engine
// poses with bones, with PanoMan's shapes on top as named morph targets.
//
//   - the skeleton: the model's joints regressed from the identity's rest shape (J = R V, the
//     joint regressor of core/rig/skeleton.h), each a glTF node at its rest position;
//   - the skin weights: the artist weights of the template rig (MakeHuman's, core/rig/mh_body.h),
//     which are the model's as the model shares the template's vertex order;
//   - the chosen components as morph targets: the identity posed by one component at weight 1
//     (the edge of what the model was trained on: every weight spans [-1, 1]), the others neutral;
//   - optionally pose correctives: at sampled poses, the offset that makes the skinned mesh
//     PanoMan's own mesh (Eq. 3-5 at that pose), carried back through the skinning so that an
//     engine adds it before skinning, as glTF applies morph targets.
//
// glTF skinning is linear blend skinning; the template rig's own skinning (skinMesh) is dual
// quaternion with twist distribution. An engine that skins the file therefore shows the candy
// wrapper at a twisted forearm; the correctives (and the animation export) carry PanoMan's mesh,
// which has none.

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "core/geometry/mesh.h"
#include "core/io/gltf_io.h"
#include "core/model/model.h"
#include "core/rig/skinning.h"

namespace panoman {

/// PanoMan's mesh of the avatar's identity at a pose (#V by 3, placed as the skeleton says): what
/// the correctives are made from. core/solve/joint_pose.h's poseFromJoints is the one to use.
using PoseMesher = std::function<Points(const SkeletonPose&)>;

struct RigExportOptions {
  /// Components as "GROUP.KIND.INDEX" (body.ra.3, as `panoman pose --beta`), each a morph target
  /// of that name; "all" for every component of the model.
  std::vector<std::string> components;
  int correctives = 0;  ///< sampled poses (core/rig/pose_sampler.h), each a morph target
  std::uint64_t seed = 1;
  double poseAmount = 0.6;  ///< the sampler's range scale for the correctives' poses
};

/// What the file carries (see writeGlb's GlbOptions).
struct RiggedAvatar {
  Points rest;   ///< #V by 3, the identity's rest shape (m)
  Triangles F;   ///< the model's triangles
  GlbSkin skin;  ///< the model's joints at rest, the weights (8 largest per vertex, renormalised)
  std::vector<std::pair<std::string, Points>> morphTargets;  ///< components, then correctives
  /// The correctives' drivers, a JSON object for mesh.extras: {"correctives": [{"name",
  /// "target", "joints": {NAME: [x, y, z] axis-angle (rad, rest-world axes), ...}}, ...]}; empty
  /// without correctives.
  std::string extrasJson;
};

/// The 8 largest weights of each row of `weights`, renormalised to sum 1: what a glTF skin holds.
/// Throws Error if a row has no positive weight.
Eigen::SparseMatrix<double, Eigen::RowMajor> limitInfluences(
    const Eigen::SparseMatrix<double, Eigen::RowMajor>& weights, int most);

/// Linear blend skinning as glTF does it: v' = sum_j w_j (R_j v + t_j) with skeletonTransforms.
///   restV  #V by 3;  weights #V by #J;  returns #V by 3.
Points gltfSkin(const Joints& joints, const Eigen::SparseMatrix<double, Eigen::RowMajor>& weights,
                const Points& restV, const SkeletonPose& pose);

/// Builds the avatar of shape `alpha` (up to 10 entries).
///   weights  #V by #J skin weights (the template rig's), rows summing to 1
///   mesher   needed when options.correctives > 0 (else may be empty)
/// Throws Error naming the option when a component is unknown or out of range, the weights do
/// not fit the model, or correctives are asked for without a mesher.
RiggedAvatar makeRiggedAvatar(const PanoManModel& model, const Eigen::VectorXd& alpha,
                              const Eigen::SparseMatrix<double, Eigen::RowMajor>& weights,
                              const RigExportOptions& options, const PoseMesher& mesher = {});

}  // namespace panoman
