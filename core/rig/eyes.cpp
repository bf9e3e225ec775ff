#include "core/rig/eyes.h"

#include <Eigen/LU>
#include <Eigen/SVD>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>

#include "core/base/error.h"
#include "core/io/file_bytes.h"
#include "core/io/mesh_io.h"

namespace panoman {
namespace {

/// The rotation R minimising sum_i |R (a_i - mean a) - (b_i - mean b)|^2 (Kabsch, det R = +1).
Eigen::Matrix3d bestRotation(const Points& a, const Points& b) {
  const Eigen::RowVector3d ma = a.colwise().mean(), mb = b.colwise().mean();
  const Eigen::Matrix3d H = (a.rowwise() - ma).transpose() * (b.rowwise() - mb);
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  D(2, 2) = (svd.matrixV() * svd.matrixU().transpose()).determinant() < 0 ? -1.0 : 1.0;
  return svd.matrixV() * D * svd.matrixU().transpose();
}

int jointIndex(const std::vector<std::string>& names, const std::string& name) {
  const auto it = std::find(names.begin(), names.end(), name);
  if (it == names.end())
    throw Error("the skeleton has no joint '" + name + "' to place the eyes at");
  return static_cast<int>(it - names.begin());
}

std::array<Eigen::Vector3d, 2> eyeJoints(const BodyDressing& d, const Points& body) {
  const Points J = d.eyeRegressor * body;
  return {J.row(0).transpose(), J.row(1).transpose()};
}

GlbMaterial eyeMaterial(const BodyDressing& d) {
  GlbMaterial m;
  m.name = "eyes";
  m.baseColour = {1.0, 1.0, 1.0, 1.0};
  m.roughness = 0.2;
  m.texturePng = d.eyeTexturePng;
  return m;
}

}  // namespace

EyeRig makeEyeRig(const MhFittedMesh& eyes, const Points& restBody, const Eigen::Vector3d& eyeL,
                  const Eigen::Vector3d& eyeR) {
  EyeRig rig;
  rig.rest = eyes;
  rig.restJoint = {eyeL, eyeR};
  rig.side.resize(static_cast<std::size_t>(eyes.V.rows()));
  for (Eigen::Index i = 0; i < eyes.V.rows(); ++i)
    rig.side[static_cast<std::size_t>(i)] = eyes.V(i, 0) > 0 ? 0 : 1;
  for (int s = 0; s < 2; ++s) {
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
    for (Eigen::Index i = 0; i < eyes.V.rows(); ++i) {
      if (rig.side[static_cast<std::size_t>(i)] != s) continue;
      lo = lo.cwiseMin(eyes.V.row(i).transpose());
      hi = hi.cwiseMax(eyes.V.row(i).transpose());
    }
    if (lo.x() > hi.x())
      throw Error(std::string("the eye mesh has no vertices for the ") +
                  (s == 0 ? "left" : "right") + " eye");
    const Eigen::Vector3d shift = rig.restJoint[static_cast<std::size_t>(s)] - 0.5 * (lo + hi);
    for (Eigen::Index i = 0; i < eyes.V.rows(); ++i)
      if (rig.side[static_cast<std::size_t>(i)] == s) rig.rest.V.row(i) += shift.transpose();
  }
  for (Eigen::Index v = 0; v < restBody.rows(); ++v) {
    const Eigen::Vector3d p = restBody.row(v).transpose();
    if ((p - eyeL).norm() < kEyeHeadRadius_m || (p - eyeR).norm() < kEyeHeadRadius_m)
      rig.headVertices.push_back(static_cast<int>(v));
  }
  rig.headRest.resize(static_cast<Eigen::Index>(rig.headVertices.size()), 3);
  for (std::size_t k = 0; k < rig.headVertices.size(); ++k)
    rig.headRest.row(static_cast<Eigen::Index>(k)) = restBody.row(rig.headVertices[k]);
  return rig;
}

EyePlacement eyePlacement(const EyeRig& rig, const Points& body, const Eigen::Vector3d& eyeL,
                          const Eigen::Vector3d& eyeR) {
  EyePlacement at;
  Points head(rig.headRest.rows(), 3);
  for (std::size_t k = 0; k < rig.headVertices.size(); ++k)
    head.row(static_cast<Eigen::Index>(k)) = body.row(rig.headVertices[k]);
  if (rig.headRest.rows() >= 3) at.rotation = bestRotation(rig.headRest, head);
  // The eyes scale with the flesh around them (the rms distance of those vertices from their
  // centroid), so a child's or a larger head keeps its eyeballs in their sockets.
  if (rig.headRest.rows() >= 3) {
    const double r0 = (rig.headRest.rowwise() - rig.headRest.colwise().mean()).squaredNorm();
    const double r1 = (head.rowwise() - head.colwise().mean()).squaredNorm();
    if (r0 > 0 && r1 > 0) at.scale = std::sqrt(r1 / r0);
  }
  at.centre = {eyeL, eyeR};
  return at;
}

Points placeEyes(const EyeRig& rig, const EyePlacement& at) {
  Points out(rig.rest.V.rows(), 3);
  for (Eigen::Index i = 0; i < out.rows(); ++i) {
    const auto s = static_cast<std::size_t>(rig.side[static_cast<std::size_t>(i)]);
    out.row(i) =
        (at.scale * at.rotation * (rig.rest.V.row(i).transpose() - rig.restJoint[s]) + at.centre[s])
            .transpose();
  }
  return out;
}

Points placeEyes(const EyeRig& rig, const Points& body, const Eigen::Vector3d& eyeL,
                 const Eigen::Vector3d& eyeR) {
  return placeEyes(rig, eyePlacement(rig, body, eyeL, eyeR));
}

std::optional<BodyDressing> loadBodyDressing(const std::string& assetsDir, const Triangles& F,
                                             const Points& restBody,
                                             const Eigen::SparseMatrix<double>& regressor,
                                             const std::vector<std::string>& jointNames) {
  if (restBody.rows() != kMhBodyVertexCount) return std::nullopt;
  const std::string basePath = assetsDir + "/makehuman/3dobjs/base.obj";
  const MhBaseMesh base = readMhBaseMesh(basePath);
  BodyDressing d;
  d.uv = mhTemplateUvs(base, F, basePath);
  const int l = jointIndex(jointNames, "eye_l"), r = jointIndex(jointNames, "eye_r");
  const Eigen::SparseMatrix<double, Eigen::RowMajor> rows(regressor);
  std::vector<Eigen::Triplet<double>> entries;
  for (int k = 0; k < 2; ++k)
    for (Eigen::SparseMatrix<double, Eigen::RowMajor>::InnerIterator it(rows, k == 0 ? l : r); it;
         ++it)
      entries.emplace_back(k, static_cast<int>(it.col()), it.value());
  d.eyeRegressor.resize(2, regressor.cols());
  d.eyeRegressor.setFromTriplets(entries.begin(), entries.end());
  d.eyeTexturePng = readFileBytes(assetsDir + "/makehuman/eyes/materials/brown_eye.png",
                                  "the eyes' texture (PNG)");
  if (d.eyeTexturePng.compare(0, 8, "\x89PNG\r\n\x1a\n") != 0)
    throw Error(assetsDir + "/makehuman/eyes/materials/brown_eye.png: not a PNG file");
  const auto joints = eyeJoints(d, restBody);
  d.eyes =
      makeEyeRig(loadMhFittedMesh(assetsDir + "/makehuman/eyes/high-poly/high-poly.mhclo", base),
                 restBody, joints[0], joints[1]);
  return d;
}

Points eyesOf(const BodyDressing& d, const Points& body) {
  return placeEyes(d.eyes, eyePlacementOf(d, body));
}

EyePlacement eyePlacementOf(const BodyDressing& d, const Points& body) {
  const auto joints = eyeJoints(d, body);
  return eyePlacement(d.eyes, body, joints[0], joints[1]);
}

GlbPart eyePart(const BodyDressing& d, const Points& body) {
  GlbPart part;
  part.name = "eyes";
  part.V = eyesOf(d, body);
  part.F = d.eyes.rest.F;
  part.uv = d.eyes.rest.uv;
  part.material = eyeMaterial(d);
  return part;
}

std::array<GlbPart, 2> eyeNodes(const BodyDressing& d, const EyePlacement& at) {
  const EyeRig& rig = d.eyes;
  const Eigen::Quaterniond rotation = Eigen::Quaterniond(at.rotation).normalized();
  std::array<GlbPart, 2> out;
  for (int s = 0; s < 2; ++s) {
    GlbPart& part = out[static_cast<std::size_t>(s)];
    part.name = s == 0 ? "eye_l" : "eye_r";
    part.material = eyeMaterial(d);
    // This eyeball's vertices, renumbered, about its rest joint.
    std::vector<int> index(rig.side.size(), -1);
    std::vector<int> kept;
    for (std::size_t i = 0; i < rig.side.size(); ++i)
      if (rig.side[i] == s) {
        index[i] = static_cast<int>(kept.size());
        kept.push_back(static_cast<int>(i));
      }
    part.V.resize(static_cast<Eigen::Index>(kept.size()), 3);
    for (std::size_t k = 0; k < kept.size(); ++k)
      part.V.row(static_cast<Eigen::Index>(k)) =
          rig.rest.V.row(kept[k]) - rig.restJoint[static_cast<std::size_t>(s)].transpose();
    std::vector<Eigen::Index> tris;
    for (Eigen::Index f = 0; f < rig.rest.F.rows(); ++f) {
      int on = 0;
      for (int c = 0; c < 3; ++c) on += rig.side[static_cast<std::size_t>(rig.rest.F(f, c))] == s;
      if (on != 0 && on != 3)
        throw Error("the eye mesh's triangle " + std::to_string(f) + " joins the two eyeballs");
      if (on == 3) tris.push_back(f);
    }
    part.F.resize(static_cast<Eigen::Index>(tris.size()), 3);
    if (!rig.rest.uv.empty()) part.uv.corner.resize(part.F.rows(), 3);
    for (std::size_t t = 0; t < tris.size(); ++t)
      for (int c = 0; c < 3; ++c) {
        const auto row = static_cast<Eigen::Index>(t);
        part.F(row, c) = index[static_cast<std::size_t>(rig.rest.F(tris[t], c))];
        if (!rig.rest.uv.empty()) part.uv.corner(row, c) = rig.rest.uv.corner(tris[t], c);
      }
    if (!rig.rest.uv.empty()) part.uv.uv = rig.rest.uv.uv;
    part.translation = at.centre[static_cast<std::size_t>(s)];
    part.rotation = rotation;
    part.scale = at.scale;
    part.childOfBody = true;
  }
  return out;
}

void writeBody(const std::string& path, const TriMesh& body, const BodyDressing* dressing,
               GlbOptions options) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (ext == ".glb") {
    if (dressing) {
      options.uv = dressing->uv;
      options.parts.push_back(eyePart(*dressing, body.V));
    }
    writeGlb(path, body.V, body.F, options);
  } else if (ext == ".obj" && dressing) {
    writeObjWithUvs(path, body, dressing->uv);
  } else {
    writeMesh(path, body);
  }
}

}  // namespace panoman
