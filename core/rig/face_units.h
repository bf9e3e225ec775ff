#pragma once
// MakeHuman's real face data on the template (issue 18): the artists' sculpted expression units
// (targets/expression/units/{african,asian}: 24 unit types in two nearly equal sets) and the face
// pose units of the default skeleton (poseunits/face-poseunits.bvh: one frame per unit, posed
// through the artist skin weights default_weights.mhw). The paper learns its face components from
// FaceWarehouse's captured faces (§4.3); these are what this project may ship instead.
//
// A face mix is what MakeHuman's expression mixer makes: unit displacements added at strengths,
// then the face bones turned by the strength-weighted sum of the pose units' rotations (as
// axis-angle vectors: each unit turns only a few face bones, so the sum of small rotations is
// their composition to first order), skinned linearly with the artist weights. The 8 tongue
// units move only the tongue helper, which is not part of the template: they are left out.
//
// Units are named by their file / frame name: expression unit types such as "mouth-open",
// "eyebrows-left-up"; pose units such as "JawDrop", "LeftBrowDown". Left / right is the
// character's ("left" / "Left" is +x).

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <string>
#include <string_view>
#include <vector>

#include "core/geometry/mesh.h"
#include "core/io/makehuman_assets.h"

namespace panoman {

/// The 24 expression unit types, in a fixed order (the theta columns' order).
const std::vector<std::string>& expressionUnitTypes();
/// The sets of sculpted units: "african", "asian".
const std::vector<std::string>& expressionUnitSets();
/// The 51 face pose units (face-poseunits.json's framemapping without "Rest" and the tongue).
const std::vector<std::string>& facePoseUnitNames();

/// The mirror image's name: every "left" <-> "right" and "Left" <-> "Right" swapped
/// ("eye-left-closure" <-> "eye-right-closure", "LeftEyeturnRight" <-> "RightEyeturnLeft");
/// the name itself when it has no side ("mouth-open", "JawDrop").
std::string mirroredFaceUnitName(const std::string& name);

/// The expression columns the dataset's theta labels carry after the face rig's 43
/// (expressionNames()): "unit.<type>" for each expressionUnitTypes(), then "poseunit.<name>" for
/// each facePoseUnitNames().
std::vector<std::string> faceUnitColumnNames();
/// Index of each faceUnitColumnNames() entry's mirror image (by mirroredFaceUnitName).
std::vector<int> faceUnitColumnMirror();

/// The frame names of a face pose unit file (face-poseunits.json: a JSON object whose
/// "framemapping" is an array of frame names, frame k of the BVH called name k; other keys are
/// metadata), trailing blanks trimmed. Checks: valid JSON, an object, framemapping present and
/// an array of non-empty strings, no name twice, a "Rest" frame. Throws Error naming `source`.
std::vector<std::string> parseFacePoseUnitFrames(std::string_view text, const std::string& source);

/// The weights of one face mix.
struct FaceMix {
  int set = 0;                ///< which set of expression units (index of expressionUnitSets())
  Eigen::VectorXd units;      ///< one strength per expressionUnitTypes() (0: not used)
  Eigen::VectorXd poseUnits;  ///< one strength per facePoseUnitNames()
  bool mirrored = false;      ///< the mix's displacement mirrored through x = 0 afterwards
  /// The label: units then pose units, as faceUnitColumnNames(); for a mirrored mix the weights
  /// sit at their mirror images' columns.
  std::vector<double> columns() const;
};

/// MakeHuman's face units on the template's body vertices (kMhBodyVertexCount of base.obj).
class FaceUnits {
 public:
  /// Throws Error naming the asset when a unit's target or the pose unit file is missing or a
  /// pose unit's bone is not in the skeleton.
  explicit FaceUnits(const MakeHumanAssets& mh);

  int numVertices() const { return nv_; }

  /// Displacement (#V by 3, m) of expression unit `type` of `set` at strength 1.
  const Points& unitDisplacement(int set, int type) const { return units_[set][type]; }

  /// Where MakeHuman's bones have their heads in `all` (base.obj's vertices of a person, in the
  /// template's frame and metres, as MhBodyMaker::macroVertices), one row per skeleton bone.
  Points boneHeads(const Points& all) const;

  /// `rest` (#V by 3) with `mix` applied: units, then the pose units through the skin weights
  /// about `heads` (boneHeads of the person), then the mirroring.
  ///   mirror  mirrorMap of the template (needed when mix.mirrored)
  Points apply(const FaceMix& mix, const Points& rest, const Points& heads,
               const std::vector<int>& mirror = {}) const;

  /// Only the pose units of `weights` (one per facePoseUnitNames()) on `rest`, about `heads`.
  Points posed(const Eigen::VectorXd& weights, const Points& rest, const Points& heads) const;

 private:
  int nv_ = 0;
  std::vector<std::vector<Points>> units_;  // [set][type]
  std::vector<int> parents_;                // per bone, parent-first order below
  std::vector<int> order_;                  // bones with parents before children
  std::vector<std::vector<int>> headVertices_;
  /// Per pose unit, per bone: the local rotation at strength 1 as an axis-angle vector (template
  /// axes), zero where the unit does not turn the bone.
  std::vector<Eigen::MatrixXd> rotations_;
  Eigen::SparseMatrix<double, Eigen::RowMajor> weights_;  // #V by #bones, rows summing to 1
};

/// Mirrors a displacement: V = rest + d becomes rest + d', d'(v) = reflect(d(mirror(v))), reflect
/// negating x.
Points mirroredDisplacement(const Points& rest, const Points& V, const std::vector<int>& mirror);

}  // namespace panoman
