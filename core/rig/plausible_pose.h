#pragma once
// Making a drawn pose one the skin can take: the synthesis's body and hand samples and the held-out
// evaluation's poses go through the same check and the same toning (docs/method.md, "Quality").

#include <vector>

#include "core/geometry/mesh.h"
#include "core/geometry/topology.h"
#include "core/rig/skinning.h"

namespace panoman {

/// What a posed sample must meet against its rest shape: finite, at most 0.1 % of triangles
/// flipped against their neighbours (flippedTriangles), every edge within x0.5-x2 of its rest
/// length.
bool skinCanTake(const Topology& topo, const Points& rest, const Points& V);

/// How much of a drawn pose a sample keeps, per joint (1 = as drawn): `swing` scales the
/// axis-angle of a joint's rotation; at a twisting joint (skin.twistChild) it scales the swing
/// only, and `twist` the turn about the bone, split as skinMesh splits them.
struct JointTone {
  Eigen::VectorXd swing, twist;
  explicit JointTone(Eigen::Index nj) : swing(Eigen::VectorXd::Ones(nj)), twist(swing) {}
};

/// `pose` with every joint's rotation scaled by `tone` (the root translation kept).
SkeletonPose attenuatedJoints(const SkeletonPose& pose, const JointTone& tone,
                              const SkinningRig& skin);

/// The rotated joints whose skin fails skinCanTake in V: those carrying (weight >= 0.1) a vertex
/// of a failing edge or flipped triangle, and their parents (a forearm's twist moves the hand's
/// skin, which the wrist carries). A joint counts only when it is rotated (a turn below 0.5
/// degrees changes nothing); with none found, all do. #J flags.
std::vector<char> failingJoints(const Topology& topo, const Points& rest, const Points& V,
                                const SkinningRig& skin, const SkeletonPose& pose);

/// A drawn pose made one the skin can take, and its mesh.
struct PlausiblePose {
  SkeletonPose pose;  ///< the toned pose
  Points V;           ///< skinMesh of it on `posedRest`
  int attempts = 0;   ///< failed checks before it (0: the draw as it was)
  bool ok = false;    ///< false only when kPlausibleMaxAttempts did not suffice
};

inline constexpr int kPlausibleMaxAttempts = 60;

/// Tones `drawn` down only where its skin fails: each failed check takes 0.15 of the swing of
/// the failing joints (failingJoints), and of their twist once the swing is below 0.3, because
/// bending is what creases a joint's skin and a twisted forearm that keeps its cross-section is
/// worth learning; past half the attempts every joint is toned. `posedRest` is what is skinned
/// (the rest, or the rest with an expression); the check is against `rest`.
PlausiblePose makePlausible(const Topology& topo, const Points& rest, const Points& posedRest,
                            const SkinningRig& skin, const SkeletonPose& drawn);

}  // namespace panoman
