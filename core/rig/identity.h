#pragma once
// Synthetic identities: plausible people made from the template by changing bone lengths,
// widths, girths, muscle, belly, fat, and head, hand and foot size. The rest shapes of the
// built-in model's population (paper Eq. 2 is the PCA of such shapes).

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <random>
#include <string>
#include <vector>

#include "core/geometry/mesh.h"
#include "core/rig/skinning.h"

namespace panoman {

/// Shape parameters of one person, each a relative change against the template (0 = template)
/// unless it says metres. Left and right sides always change together.
struct IdentityParams {
  double height = 0;    ///< log of the overall scale
  double upperArm = 0;  ///< bone-length scales - 1
  double forearm = 0;
  double thigh = 0;
  double shank = 0;
  double torso = 0;
  double neck = 0;
  double shoulderWidth = 0;  ///< clavicle length
  double hipWidth = 0;       ///< pelvis to hip joints
  double armGirth = 0;       ///< radial scales - 1 about the bones of a region
  double legGirth = 0;
  double chestGirth = 0;
  double waistGirth = 0;
  double neckGirth = 0;
  double muscle = 0;   ///< extra girth mid-bone on upper arms, forearms, thighs, calves
  double belly_m = 0;  ///< outward displacement at the belly (m)
  double fat_m = 0;    ///< outward displacement of the whole body but hands, face, feet (m)
  double head = 0;     ///< uniform scales - 1
  double hand = 0;
  double foot = 0;

  static const std::vector<std::string>& names();
  Eigen::VectorXd toVector() const;  ///< in the order of names()
  /// Every parameter times s (s = 0: the template, 1: unchanged).
  IdentityParams scaled(double s) const;
};

/// A person drawn from a population model (latent size, build and a male-female axis plus
/// independent noise, each clamped to 2.5 standard deviations).
IdentityParams sampleIdentity(std::mt19937_64& rng);

/// Makes rest shapes of identities from the template and its skeleton.
class IdentityGenerator {
 public:
  /// V, F     the template;  joints  its skeleton (names as in assets/skeleton.json)
  /// weights  #V by #J skinning weights of the template (rows sum to 1)
  IdentityGenerator(const Points& V, const Triangles& F, const Joints& joints,
                    const Eigen::SparseMatrix<double, Eigen::RowMajor>& weights);

  /// The identity's rest shape (#V by 3, feet on the template's floor level) and its joints
  /// (#J by 3), moved the same way.
  struct Identity {
    Points V;
    Points joints;
  };
  Identity make(const IdentityParams& p) const;

 private:
  struct JointRole {
    double IdentityParams::*boneScale = nullptr;   ///< scales the bone from the parent
    double IdentityParams::*alongScale = nullptr;  ///< scales the region along its bone
    double IdentityParams::*girth = nullptr;       ///< radial scale of the region
    double IdentityParams::*uniform = nullptr;     ///< uniform scale of the region
    bool muscle = false;
    int axisChild = -1;  ///< the child defining the region's bone axis
  };
  Points scaledJoints(const IdentityParams& p, double scale) const;

  Points V_;
  Triangles F_;
  Joints joints_;
  Eigen::SparseMatrix<double, Eigen::RowMajor> weights_;
  std::vector<JointRole> roles_;
  Eigen::VectorXd bellyMask_, fatMask_;
  double floor_ = 0;
};

}  // namespace panoman
