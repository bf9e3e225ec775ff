#pragma once
// MakeHuman's people on the template (docs/method.md, "The shape population"): bodies from
// MakeHuman's macro model, local variation of the project's own on top, MakeHuman's joints (the
// centroids of the joint-* cubes of base.obj, which every target moves with the body), and the
// mapping of MakeHuman's skeleton and artist skin weights onto the template's 55 joints.
//
// Frames: every position here is in the template's frame (metres, Y up, mhToTemplateMetres),
// with the feet put on the template's floor (the lowest body vertex at the template's lowest y),
// so that people of every height stand on the same ground.

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <random>
#include <string>
#include <vector>

#include "core/geometry/mesh.h"
#include "core/io/makehuman_assets.h"
#include "core/rig/identity.h"
#include "core/rig/skeleton.h"

namespace panoman {

/// A template joint and the MakeHuman joint cube it stands for, matched by anatomy: wrist =
/// hand, elbow, shoulder, clavicle, hip = upper-leg, knee, ankle, eye, head, neck; thumb CMC /
/// MCP / IP = finger-1-1/2/3; other fingers MCP / PIP / DIP = finger-N-1/2/3.
struct MhJointPair {
  std::string joint;  ///< a name of kTemplateJointNames
  std::string cube;   ///< a base.obj group, e.g. "joint-l-hand"
};

/// The 48 pairs above, left before right. The template's pelvis, spine, jaw and toes have no
/// counterpart of the same anatomy and are not listed.
const std::vector<MhJointPair>& mhJointPairs();

/// Whether `joint` (a template joint name) is a finger or thumb joint.
bool isFingerJoint(const std::string& joint);

/// A person: MakeHuman's macro parameters and local variation on top.
struct MhPerson {
  MhMacroParameters macro;
  /// Local variation (limb lengths and girths, belly, hips, shoulders, ...): IdentityParams with
  /// height = 0 (MakeHuman's height modifier sets the height). All zero: the macro body itself.
  IdentityParams local;
};

/// Macro parameters drawn uniformly: gender, age parameter (so 1-90 years as MakeHuman spaces
/// them), muscle, weight and height each uniform in [0, 1], ethnic shares uniform on the simplex.
MhMacroParameters sampleMhMacro(std::mt19937_64& rng);

/// `p` toned down towards the default human by s in [0, 1] (0: the default, 1: p).
MhMacroParameters tonedMhMacro(const MhMacroParameters& p, double s);

/// The macro and local parameters in one row, in the order of mhPersonParameterNames().
Eigen::VectorXd mhPersonVector(const MhPerson& person);
/// "mh_gender", "mh_age", "mh_muscle", "mh_weight", "mh_african", "mh_asian", "mh_caucasian",
/// "mh_height", then IdentityParams::names().
const std::vector<std::string>& mhPersonParameterNames();

/// Local variation: sampleIdentity's draw without its overall size (height = 0), times `scale`.
IdentityParams sampleMhLocalVariation(std::mt19937_64& rng, double scale);

/// Makes MakeHuman bodies. Holds the assets' base mesh and targets (copied), so it outlives them.
class MhBodyMaker {
 public:
  /// mh        the assets (loadMakeHumanAssets)
  /// floorY_m  the height (m) at which the feet are put: the template's lowest y
  MhBodyMaker(const MakeHumanAssets& mh, double floorY_m);

  /// All base.obj vertices (body and helpers, #V_mh by 3, metres, feet on the floor) of the macro
  /// body of `p`. Throws Error if a parameter is outside [0, 1].
  Points macroVertices(const MhMacroParameters& p) const;

  /// The first kMhBodyVertexCount rows: the template's vertices.
  static Points body(const Points& all);

  /// The joint cubes' centroids in `all` (macroVertices' output), one row per mhJointPairs().
  Points pairJoints(const Points& all) const;

  /// Centroid of base.obj group `cube` in `all`. Throws Error if there is no such group.
  Eigen::Vector3d cubeCentroid(const Points& all, const std::string& cube) const;

  /// The rest shape of `person` (#V by 3, the template's vertices, feet on the floor): the macro
  /// body, then the local variation made by an IdentityGenerator about the macro body's own
  /// joints (`skeleton`'s regressor on it) with the template's skin weights.
  ///   F        the template's triangles;  weights  #V by #J skin weights, rows summing to 1
  Points personRest(const MhPerson& person, const Triangles& F, const Skeleton& skeleton,
                    const Eigen::SparseMatrix<double, Eigen::RowMajor>& weights) const;

 private:
  MhBaseMesh base_;
  std::map<std::string, MhTarget> targets_;
  std::vector<std::vector<int>> pairCubeVertices_;
  double floorY_m_;
};

/// The template joint that moves each MakeHuman bone's skin (a Skeleton's joint index per bone
/// of `mhSkeleton`, in its order). A bone with a counterpart of the same anatomy maps to it (e.g.
/// upperarm01.L -> shoulder_l, finger1-1.R -> thumb1_r, spine03 -> spine1); an extra bone
/// (twist bones, metacarpals, breasts, the face's bones, toes) merges into the joint of its
/// nearest mapped ancestor; the jaw and the eyes, which the face rig moves, merge into the head.
/// Throws Error if a bone has no mapped ancestor or `skeleton` lacks a joint named above.
std::vector<int> mhBoneJoints(const MhSkeleton& mhSkeleton, const Skeleton& skeleton);

/// MakeHuman's artist skin weights on the template's joints: each body vertex's weights of the
/// bones mapped to a joint (mhBoneJoints) summed, normalised to sum 1, weights below `minWeight`
/// dropped (and the rest renormalised).
///   returns #V by #J (#V = vertexCount, the template's body vertices), rows summing to 1
/// Throws Error naming the vertex if a body vertex has no weight.
Eigen::SparseMatrix<double, Eigen::RowMajor> mhSkinWeights(const MhWeights& weights,
                                                           const MhSkeleton& mhSkeleton,
                                                           const Skeleton& skeleton,
                                                           int vertexCount,
                                                           double minWeight = 1e-3);

/// The mean of skin weights W (#V by #J) and their mirror image (vertex i <-> its partner in
/// `mirror`, joint _l <-> _r by name), so left and right skin move alike exactly; the artists'
/// weights are nearly but not exactly symmetric.
Eigen::SparseMatrix<double, Eigen::RowMajor> symmetrisedSkinWeights(
    const Eigen::SparseMatrix<double, Eigen::RowMajor>& W, const std::vector<int>& mirror,
    const std::vector<std::string>& names);

/// How fitMhJointRegressor did, per fitted joint.
struct MhJointFitReport {
  std::vector<std::string> joints;     ///< the fitted joints
  std::vector<double> validationMm;    ///< mean distance (mm) on the validation people
  std::vector<double> geometricMm;     ///< the same for the geometric regressor it started from
  double lambda = 0;                   ///< the ridge weight chosen on the validation people
  /// With posed bodies (MhJointFitOptions::posedPeople > 0), per fitted joint: the mean distance
  /// (mm) on the validation people's posed bodies between the regressed joint and where the
  /// skeleton puts it, for the fitted row and for the row fitted on rest bodies alone, and the
  /// posed weight chosen.
  std::vector<double> posedMm, posedRestOnlyMm, restOnlyMm, posedWeight;
};

struct MhJointFitOptions {
  int people = 160;             ///< training people (plus the default human)
  int validationPeople = 60;    ///< drawn from another stream, choose the ridge weight
  std::uint64_t seed = 17;
  int nearestVertices = 48;     ///< support: the geometric row's vertices and this many nearest
  /// Posed bodies: this many training people (and a quarter as many validation people) each
  /// skinned with the artist weights in `posesPerPerson` poses of the pose sampler (a body pose
  /// and a hand gesture); 0 fits rest bodies alone.
  int posedPeople = 24;
  int posesPerPerson = 8;
};

/// The joint regressor fitted over MakeHuman's macro population (as SMPL learns its own): rows of
/// the joints of mhJointPairs() refitted, every other row kept. Each refitted row stays a fixed
/// affine combination of body vertices (weights sum to 1), on the vertices of the geometric row
/// and the `nearestVertices` body vertices nearest the joint on the template. It minimises
///   sum_people |X_p^T w - c_p|^2 + lambda N |w - w_geometric|^2,   sum w = 1,
/// c_p the cube centroid of person p, with lambda chosen from a grid by the validation people.
/// Left joints are fitted on left and mirrored right data together and the right rows are their
/// mirror images; midline joints are fitted on symmetric supports with mirrored data too.
///
/// With posed bodies (options.posedPeople > 0) the rows are fitted once on rest bodies, then
/// again with a second term mu sum_q |D_q^T w|^2 over posed bodies q: D_q holds, per support
/// vertex, its skinned position minus where the rigid motion of the joint's parent bone takes
/// it, so D_q^T w (w affine) is how far the regressed joint of the posed body lies from the
/// posed skeleton's joint. A bent elbow squeezes the ring of vertices a rest-fitted row averages;
/// this term moves the row towards vertices the bend does not move (the hinge's sides, the
/// parent bone). Poses: the pose sampler toned where the skin fails (makePlausible), skinned
/// with the artist weights; mu (with lambda) is chosen by the sum of the rest and the posed
/// validation errors, mu = 0 among the choices.
///   geometric  the template skeleton (computeTemplateSkeleton)
///   templateV  #V by 3 template positions, for the nearest vertices and the mirror map
///   F          the template's triangles (the posed bodies' skin checks)
Skeleton fitMhJointRegressor(const Skeleton& geometric, const MakeHumanAssets& mh,
                             const Points& templateV, const Triangles& F,
                             const MhJointFitOptions& options = {},
                             MhJointFitReport* report = nullptr);

}  // namespace panoman
