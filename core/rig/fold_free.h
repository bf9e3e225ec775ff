#pragma once
// Retargeted motion the body can take without folding its skin. A clip recorded on another body
// puts our limbs where its own went: a CMU actor's arms hang straight down beside a torso
// narrower than the template's (whose rest arms are an A-pose), so the upper arm sinks into the
// side of the chest and the armpit's skin folds over; a deep knee or hip bend and the toes do
// the same. Measured on 01_03.bvh (docs/measurements.md), nearly every frame of a walk folds
// under the rig's own skinning before any model is involved.
//
// So each frame is toned where it folds, as the training data's poses are (core/rig/
// plausible_pose.h): the joints that carry a folded edge (skin weight >= 0.1 on one of its two
// triangles' vertices), and their parents, give up a share of their swing until the rig's
// skinning of the frame has no folded edge (an edge whose two triangles face apart, normals with
// a negative dot product, where they did not at rest). Then, per joint, the tone is the smallest
// over a window of neighbouring frames, so a toned joint eases in and out instead of jumping.

#include <functional>
#include <vector>

#include "core/geometry/mesh.h"
#include "core/geometry/topology.h"
#include "core/rig/plausible_pose.h"
#include "core/rig/skinning.h"

namespace panoman {

/// Edges whose two triangles face apart (normals with a negative dot product) in `pose` but not
/// at `rest`: a fold. Boundary edges never count.
///   minRestCos  only edges whose rest normals have at least this cosine count (-1: all that
///               do not face apart at rest). Some edges are creases already at rest (the groin,
///               between the toes, the ears: normals 70-85 degrees apart), and a small motion
///               turns them past 90 degrees without any skin folding over.
std::vector<int> foldedEdgeList(const Topology& topo, const Points& rest, const Points& pose,
                                double minRestCos = -1);

/// Smoothing the skin where a posed mesh still folds (the last step of posing by joints,
/// core/solve/joint_pose.h). Each round finds the folded edges (foldedEdgeList, every edge that
/// did not face apart at rest), takes the vertices of their two triangles and `rings` rings of
/// neighbours around them, and moves each of those a share `step` towards the mean of its
/// neighbours (the umbrella operator, Jacobi: all from the same positions). A fold is a pleat or
/// a crease turned past 90 degrees; the umbrella step opens it over the few edges around it, as
/// skin rounds a crease, and leaves the rest of the mesh untouched. Rounds stop when nothing
/// folds or after maxRounds; the region grows by a ring every 10 rounds a fold persists.
/// A fold the rounds do not open is not a pleat but a limb bent shut (an elbow at 145 degrees,
/// the forearm through the upper arm): smoothing there only shrinks the tube into a spike (5 cm
/// at such an elbow, measured: docs/measurements.md). So with revertUnopened, each connected
/// patch of moved skin that still holds a folded edge at the end goes back to where it was, and
/// only the opened pleats stay smoothed. No vertex moves further than maxMove_m.
struct FoldRelaxOptions {
  int maxRounds = 60;
  int rings = 1;
  double step = 0.5;
  double maxMove_m = 0.05;  ///< > 0
  bool revertUnopened = true;
};

struct FoldRelaxReport {
  int before = 0;  ///< folded edges before
  int after = 0;   ///< and after
  int rounds = 0;
  int moved = 0;         ///< vertices moved at least once
  double maxMove_m = 0;  ///< the largest distance a vertex moved
};

/// Relaxes the folds of `V` (#V by 3, in place) against `rest` as FoldRelaxOptions says.
/// Throws Error if V and rest differ in size from the topology or maxMove_m is not positive.
FoldRelaxReport relaxFolds(const Topology& topo, const Points& rest, Points& V,
                           const FoldRelaxOptions& options = {});

struct FoldFreeOptions {
  double step = 0.15;    ///< share of the remaining swing each failed check takes away
  int maxAttempts = 30;  ///< per frame; after it the frame keeps what it has reached
  int window = 3;        ///< frames each side over which a joint's tone is the smallest
  /// Folds of edges that are creases at rest (normals' cosine below this) do not tone a frame:
  /// foldedEdgeList's minRestCos. 0.5: 60 degrees.
  double minRestCos = 0.5;
  /// Whether a frame folds is asked of the rig's skinning after relaxFolds (relaxRounds rounds),
  /// as posing by joints relaxes its meshes (JointPoseOptions::relaxFolds): a pleat that the
  /// relaxation opens does not tone the clip, only a fold it cannot open (an arm pressed into the
  /// chest), so the clip keeps more of its motion. false: of the skinning as it is.
  bool relaxFirst = false;
  /// Fewer rounds than posing's 60 leave a margin: the rig's body is not quite the model's mesh.
  int relaxRounds = 20;
  /// If set, asked before each frame's toning: true stops makeFoldFree at once, the poses as
  /// they were (FoldFreeReport::cancelled), so that a caller on a worker thread can give up a
  /// clip nobody waits for any more.
  std::function<bool()> cancelled;
};

struct FoldFreeReport {
  int frames = 0;
  int toned = 0;             ///< frames with some joint toned
  int stillFolded = 0;       ///< frames whose skinning still folds (minRestCos) after the smoothing
  double meanSwingKept = 1;  ///< mean over toned (frame, joint) pairs of the swing kept
  double minSwingKept = 1;
  double jointShiftMeanMm = 0;  ///< mean over frames and joints of how far toning moved a joint
  bool cancelled = false;       ///< FoldFreeOptions::cancelled stopped it; the poses are as given
};

/// Tones `poses` (in place) as described at the top, with `skin` (the identity's rig) and
/// `rest` its rest shape.
FoldFreeReport makeFoldFree(std::vector<SkeletonPose>& poses, const Topology& topo,
                            const Points& rest, const SkinningRig& skin,
                            const FoldFreeOptions& options = {});

}  // namespace panoman
