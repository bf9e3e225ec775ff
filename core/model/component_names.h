#pragma once
// Names of the body and hand components (issue 19, item 6): each component named from its
// support and its kind, through the artist skin weights, e.g. "body.ra.12 · left elbow · bend"
// or "hand.rl.3 · right index 2 · stretch". The ids stay as they are; names are labels beside
// them.
//
// A component's support is where its column is non-zero: each edge's |value| is carried to its
// two vertices, and each bone scores the sum of its vertices' magnitudes times their skin
// weights. The bone that scores most names the region: its segment ("left forearm") when it
// holds the support alone, or the joint between it and its parent or child ("left elbow") when
// that neighbour scores at least kJointShare of what the two score together (a bend component
// lives across a joint). The kind names what it does: RL changes edge lengths ("stretch"), RA
// dihedral angles ("bend").

#include <string>
#include <vector>

#include "core/model/model.h"
#include "core/rig/skinning.h"

namespace panoman {

/// The second bone's share of the top two that makes the region a joint, not a segment.
inline constexpr double kJointShare = 0.3;

struct ComponentName {
  std::string id;      ///< "body.ra.12"
  std::string region;  ///< "left elbow", "right forearm", "neck"
  std::string action;  ///< "bend" (ra) or "stretch" (rl)
  std::string label() const { return id + " · " + region + " · " + action; }
};

/// A joint of the template skeleton as an artist says it: "elbow_l" -> "left elbow",
/// "index2_r" -> "right index 2", "spine1" -> "spine 1".
std::string jointDisplayName(const std::string& joint);
/// The body part a joint's skin weights move (its bone's segment): "elbow_l" -> "left forearm",
/// "knee_r" -> "right shin", "pelvis" -> "pelvis".
std::string segmentDisplayName(const std::string& joint);

/// The region (as a component's, above) of a weighting of the vertices (#V, >= 0): e.g. the
/// ends of folded edges, to say where a pose folds. "nowhere" for an all-zero weighting.
std::string regionOf(const PanoManModel& model, const SkinningRig& skin,
                     const Eigen::VectorXd& vertexWeight);

/// Names of every body and hand component of `model` (body then hand, rl then ra, in index
/// order), from `skin` (#V by #J weights of the model's skeleton, the template's artist weights).
/// Throws Error if the weights do not have the model's vertex and joint counts.
std::vector<ComponentName> nameComponents(const PanoManModel& model, const SkinningRig& skin);

}  // namespace panoman
