#include "core/rig/template_rig.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>

#include "core/base/error.h"
#include "core/io/template_mesh.h"
#include "core/rig/face_landmarks.h"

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

/// End of the bone of each leaf joint: the vertex farthest along the parent -> joint direction
/// within a cylinder around it (a fingertip, the toe tip, the top of the head).
Points leafTips(const Points& V, const Joints& joints) {
  const int nj = static_cast<int>(joints.names.size());
  Points tips = Points::Constant(nj, 3, std::numeric_limits<double>::quiet_NaN());
  for (int j = 0; j < nj; ++j) {
    bool leaf = true;
    for (int c = 0; c < nj; ++c) leaf &= joints.parents[c] != j;
    const int p = joints.parents[j];
    const std::string& n = joints.names[j];
    if (n == "head") leaf = true;  // its children (jaw, eyes) carry no skin of their own
    if (!leaf || p < 0 || n == "jaw" || n.rfind("eye", 0) == 0) continue;
    const Eigen::Vector3d a = joints.rest.row(p).transpose(), b = joints.rest.row(j).transpose();
    const Eigen::Vector3d u =
        n == "head" ? Eigen::Vector3d::UnitY() : Eigen::Vector3d((b - a).normalized());
    const double radius = n == "head" ? 0.08 : 0.6 * (b - a).norm();
    double best = 0;
    for (Eigen::Index v = 0; v < V.rows(); ++v) {
      const Eigen::Vector3d d = V.row(v).transpose() - b;
      const double along = d.dot(u);
      if (along > best && (d - along * u).norm() < radius) {
        best = along;
        tips.row(j) = V.row(v);
      }
    }
  }
  return tips;
}

/// The mean of the weights and their mirror image (vertex i <-> its mirror partner, joint _l <->
/// _r), so left and right skin move alike exactly; bone heat alone breaks ties on the midline
/// by rounding.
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
  BoneHeatOptions options;
  options.skinned.assign(rig.skeleton.names.size(), true);
  for (size_t j = 0; j < rig.skeleton.names.size(); ++j) {
    const std::string& n = rig.skeleton.names[j];
    if (n == "jaw" || n.rfind("eye", 0) == 0) options.skinned[j] = false;  // the face rig's
  }
  options.tips = leafTips(rig.mesh.V, rig.skin.joints);
  // Bones from the head into the face (to 85 % of the way to the skin), so the face is bound to
  // the head; the face rig moves jaw and lids on top.
  const FaceLandmarks face = readFaceLandmarks(assetsDir + "/face_landmarks.json");
  const int head = rig.skeleton.index("head");
  const Eigen::Vector3d headAt = rig.skin.joints.rest.row(head).transpose();
  for (const char* name : {"nose_tip", "chin", "mouth_corner_L", "mouth_corner_R", "cheek_L",
                           "cheek_R", "forehead"}) {
    const Eigen::Vector3d p = rig.mesh.V.row(face.vertex(name)).transpose();
    options.extraBones.emplace_back(head, headAt + 0.85 * (p - headAt));
  }
  rig.skin.weights =
      symmetrised(computeBoneHeatWeights(rig.mesh.V, rig.mesh.F, rig.skin.joints, options),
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
