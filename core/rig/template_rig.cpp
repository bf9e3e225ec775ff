#include "core/rig/template_rig.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>

#include "core/base/error.h"
#include "core/io/template_mesh.h"
#include "core/io/makehuman.h"
#include "core/rig/face_landmarks.h"
#include "core/rig/mh_body.h"

#ifndef PANOMAN_SOURCE_ASSETS
#define PANOMAN_SOURCE_ASSETS "assets"
#endif

namespace panoman {

std::string defaultAssetsDir() {
  if (const char* env = std::getenv("PANOMAN_ASSETS"); env && *env) return env;
  return PANOMAN_SOURCE_ASSETS;
}

std::string builtinModelPath() {
  if (const char* env = std::getenv("PANOMAN_MODEL"); env && *env) return env;
  return PANOMAN_BUILTIN_MODEL;
}

const std::vector<std::string>& twistJointNames() {
  static const std::vector<std::string> names = {"shoulder_l", "shoulder_r", "elbow_l",
                                                 "elbow_r",    "hip_l",      "hip_r"};
  return names;
}

TemplateRig buildTemplateRig(const std::string& templatePath, const std::string& assetsDir) {
  TriMesh mesh = loadTemplate(templatePath);
  Topology topo(mesh.F, static_cast<int>(mesh.V.rows()), templatePath);
  Skeleton skeleton = readSkeleton(assetsDir + "/skeleton.json", static_cast<int>(mesh.V.rows()));
  TemplateRig rig{std::move(mesh), std::move(topo), std::move(skeleton), {}};
  rig.skin.joints.names = rig.skeleton.names;
  rig.skin.joints.parents = rig.skeleton.parents;
  rig.skin.joints.rest = regressJoints(rig.skeleton, rig.mesh.V);
  // MakeHuman's artist weights, its extra bones merged into the joints that carry them
  // (core/rig/mh_body.h); jaw, eyes and face bones go to the head, the face rig moves them.
  const std::string rigs = assetsDir + "/makehuman/rigs/";
  const int nv = static_cast<int>(rig.mesh.V.rows());
  const MhSkeleton mhSkeleton = readMhSkeleton(rigs + "default.mhskel");
  rig.skin.weights = symmetrisedSkinWeights(
      mhSkinWeights(readMhWeights(rigs + "default_weights.mhw"), mhSkeleton, rig.skeleton, nv),
      mirrorMap(rig.mesh.V), rig.skeleton.names);
  setTwistJoints(rig.skin, rig.mesh.V, twistJointNames());
  return rig;
}

SkinningRig rigForIdentity(const TemplateRig& rig, const Points& restV, const Points& joints) {
  SkinningRig out;
  out.joints = rig.skin.joints;
  out.joints.rest = joints;
  out.weights = rig.skin.weights;
  setTwistJoints(out, restV, twistJointNames());
  return out;
}

}  // namespace panoman
