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

namespace {

/// The mean of the weights and their mirror image (vertex i <-> its mirror partner, joint _l <->
/// _r), so left and right skin move alike exactly; the artists' weights are nearly but not exactly
/// symmetric.
Eigen::SparseMatrix<double, Eigen::RowMajor> symmetrised(
    const Eigen::SparseMatrix<double, Eigen::RowMajor>& W, const Points& V,
    const std::vector<std::string>& names) {
  const std::vector<int> mirror = mirrorMap(V);
  const int nj = static_cast<int>(names.size());
  std::vector<int> partner(nj);
  for (int j = 0; j < nj; ++j) {
    std::string n = names[j];
    const std::string tail = n.size() > 2 ? n.substr(n.size() - 2) : "";
    if (tail == "_l") n.back() = 'r';
    if (tail == "_r") n.back() = 'l';
    const auto it = std::find(names.begin(), names.end(), n);
    partner[j] = it == names.end() ? j : static_cast<int>(it - names.begin());
  }
  std::vector<Eigen::Triplet<double>> t;
  for (int v = 0; v < W.outerSize(); ++v)
    for (Eigen::SparseMatrix<double, Eigen::RowMajor>::InnerIterator it(W, v); it; ++it) {
      t.emplace_back(v, static_cast<int>(it.col()), 0.5 * it.value());
      t.emplace_back(mirror[v], partner[it.col()], 0.5 * it.value());
    }
  Eigen::SparseMatrix<double, Eigen::RowMajor> out(W.rows(), W.cols());
  out.setFromTriplets(t.begin(), t.end());
  return out;
}

}  // namespace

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
  rig.skin.weights = symmetrised(
      mhSkinWeights(readMhWeights(rigs + "default_weights.mhw"), mhSkeleton, rig.skeleton, nv),
      rig.mesh.V, rig.skeleton.names);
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
