#pragma once
// The template with everything computed from it that posing and data synthesis need: topology,
// the skeleton (assets/skeleton.json: computeTemplateSkeleton refitted over MakeHuman's people),
// MakeHuman's artist skinning weights (core/rig/mh_body.h)
// and the twist distribution.

#include <string>

#include "core/geometry/mesh.h"
#include "core/geometry/topology.h"
#include "core/rig/skeleton.h"
#include "core/rig/skinning.h"

namespace panoman {

/// Where the programs find assets/: $PANOMAN_ASSETS if set, else the source tree's assets/.
std::string defaultAssetsDir();

/// Where the built-in model lives: $PANOMAN_MODEL if set, else share/panoman/panoman-model.npz in
/// the build tree (what `panoman build-model` writes without --out).
std::string builtinModelPath();

struct TemplateRig {
  TriMesh mesh;
  Topology topo;
  Skeleton skeleton;
  SkinningRig skin;  ///< joints at the template's regressed positions
};

/// Loads the template and the skeleton from `assetsDir` and computes the skinning weights.
/// Throws Error naming the file when the template or an asset is missing or damaged.
TemplateRig buildTemplateRig(const std::string& templatePath, const std::string& assetsDir);

/// The rig of another identity (same vertex order): its joints, the template's weights, twist
/// fractions from its rest shape.
///   restV  #V by 3 rest positions;  joints  #J by 3 joint positions of that identity
SkinningRig rigForIdentity(const TemplateRig& rig, const Points& restV, const Points& joints);

/// Joints whose twist is spread along their bone (upper arms, forearms, thighs).
const std::vector<std::string>& twistJointNames();

}  // namespace panoman
