#pragma once
// Motion export (issue 20, item 1): a BVH clip retargeted onto the model's skeleton, resampled,
// each frame posed by joints (theta -> beta -> mesh, core/solve/joint_pose.h) and written as a
// glTF morph-target animation that Blender plays as it imports it.
//
// The file: the body at the identity's rest shape, one morph target per frame and a "weights"
// channel. Target k is the change from frame k - 1 as the file has it so far to frame k (frame 0:
// from the rest shape), and the weights at key k are 1 for targets 0..k and 0 after, so LINEAR
// interpolation between keys k - 1 and k blends the two frames' meshes exactly as a per-frame
// target would. Vertices a frame moves by at most `tolerance` are left out of its target (a
// sparse accessor holds only those that move); what is left out is carried into the next
// frame's change, so no vertex is ever further than `tolerance` from its frame. The root's
// motion (what the retargeted pose drops) is the body node's rotation and translation channels.
//
// The eyes (a body on the template, with its BodyDressing) are two nodes "eye_l" and "eye_r",
// children of the body node, so the root channels carry them too; each is keyed at the body's
// key times with the similarity placeEyes gives that frame's body as the file holds it
// (core/rig/eyes.h: the head's rotation, the eye joint as translation, the flesh's scale). Per
// eye that is 10 floats a key (40 bytes), where morph targets on the eye mesh would cost its
// ~530 vertices x 12 bytes per frame and still move the eyeballs only linearly between keys
// (an eye turning with the head would shrink through the middle); TRS keys interpolate as the
// rigid motion they are. Both writers of an animation (`panoman animate` and the editor's
// export_animation, clip and keyframes) go through animationGlb, eyes included.

#include <Eigen/Core>
#include <functional>
#include <string>
#include <vector>

#include "core/geometry/mesh.h"
#include "core/geometry/topology.h"
#include "core/io/bvh.h"
#include "core/io/gltf_io.h"
#include "core/rig/eyes.h"
#include "core/rig/skinning.h"

namespace panoman {

struct ClipOptions {
  int first = 0;           ///< first BVH frame
  int end = -1;            ///< one past the last BVH frame; -1: the clip's end
  double fps = 0;          ///< output rate; 0: the clip's own
  bool rootMotion = true;  ///< keep the root's rotation and travel (the body node's channels)
};

/// A clip on the template skeleton, resampled: frame k at time k / fps of the output.
struct Clip {
  double fps = 0;
  std::vector<double> sourceFrame;            ///< per frame, the (fractional) BVH frame it samples
  std::vector<SkeletonPose> poses;            ///< local rotations, root at rest (Retargeter::pose)
  std::vector<Eigen::Matrix3d> rootRotation;  ///< per frame (identity without root motion)
  Points rootTravel;  ///< #K by 3 (m): the root's move since frame 0 (zero without root motion)
};

/// Retargets frames [first, end) of `motion` onto `joints` (retargetMapFor, bvhAxesFor) and
/// resamples them at `fps`: frame k samples the clip at first + k * rate / fps (BVH frames),
/// for every k that stays within [first, end - 1]; between two BVH frames each joint's rotation
/// is slerped and the root's position interpolated linearly.
/// Throws Error naming `source` for a frame range outside the clip or empty, an fps <= 0 or
/// not finite, or a clip the retargeting cannot map.
Clip retargetClip(const BvhMotion& motion, const Joints& joints, const std::string& source,
                  const ClipOptions& options);

/// "A:B" (frames A to B, B excluded; either may be left out: "A:", ":B") into options.first /
/// end. Throws Error naming `what` unless both are integers with 0 <= A < B.
void parseFrameRange(const std::string& text, const std::string& what, ClipOptions& options);

/// What writing the animation cost and kept.
struct AnimationStats {
  int frames = 0;
  double movedFraction = 0;  ///< mean over frames of the vertices each target stores
  double maxError_m = 0;     ///< largest distance of a vertex from its frame, as stored
};

/// The glTF of an animation (GlbOptions for writeGlb): the body at `rest`, the frames' meshes
/// (#V by 3 each, `rest`'s vertex order, placed with the root at rest: root motion comes from
/// clip.rootRotation / rootTravel about `pivot`, the root joint at rest) as targets and keys as
/// described at the top. mesh.extras also holds {"fps", "sourceFrames"}.
///   tolerance_m  > 0: the sparse storage's threshold; 0: every vertex of every frame stored
///   dressing     the template's UVs and eyes (loadBodyDressing, `rest`'s vertex order), or null
///                for a plain body: with it, the body's UVs and the two eye nodes with their
///                keys (eyeNodes, placed at `rest` before the animation plays)
GlbOptions animationGlb(const Points& rest, const std::vector<Points>& frames, const Clip& clip,
                        const Eigen::Vector3d& pivot, double tolerance_m,
                        const BodyDressing* dressing, AnimationStats* stats = nullptr);

/// Edges whose two triangles face apart (normals with a negative dot product) in `pose` but not
/// at `rest`: a fold.
int foldedEdges(const Topology& topo, const Points& rest, const Points& pose);

}  // namespace panoman
