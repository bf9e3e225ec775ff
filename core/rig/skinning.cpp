#include "core/rig/skinning.h"

#include <Eigen/CholmodSupport>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "core/base/error.h"
#include "core/geometry/triangle_bvh.h"

namespace panoman {
namespace {

using Vec3 = Eigen::Vector3d;

struct Segment {
  Vec3 a, b;
  int joint;
};

double distanceToSegment(const Vec3& p, const Segment& s, Vec3* closest) {
  const Vec3 d = s.b - s.a;
  const double dd = d.squaredNorm();
  const double t = dd > 0 ? std::clamp((p - s.a).dot(d) / dd, 0.0, 1.0) : 0.0;
  *closest = s.a + t * d;
  return (p - *closest).norm();
}

/// Cotangent stiffness K (positive semi-definite) and lumped vertex areas.
void cotanStiffness(const Points& V, const Triangles& F, Eigen::SparseMatrix<double>& K,
                    Eigen::VectorXd& area) {
  const int nv = static_cast<int>(V.rows());
  std::vector<Eigen::Triplet<double>> t;
  t.reserve(12 * static_cast<size_t>(F.rows()));
  area = Eigen::VectorXd::Zero(nv);
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const int idx[3] = {F(f, 0), F(f, 1), F(f, 2)};
    const Vec3 p[3] = {V.row(idx[0]), V.row(idx[1]), V.row(idx[2])};
    const double twiceArea = (p[1] - p[0]).cross(p[2] - p[0]).norm();
    for (int k = 0; k < 3; ++k) area[idx[k]] += twiceArea / 6.0;
    if (twiceArea <= 0) continue;
    for (int k = 0; k < 3; ++k) {
      // The angle at corner k is opposite the edge (k+1, k+2).
      const int i = idx[(k + 1) % 3], j = idx[(k + 2) % 3];
      const Vec3 u = p[(k + 1) % 3] - p[k], v = p[(k + 2) % 3] - p[k];
      const double w = 0.5 * u.dot(v) / twiceArea;  // cot / 2
      t.emplace_back(i, j, -w);
      t.emplace_back(j, i, -w);
      t.emplace_back(i, i, w);
      t.emplace_back(j, j, w);
    }
  }
  K.resize(nv, nv);
  K.setFromTriplets(t.begin(), t.end());
}

}  // namespace

Eigen::SparseMatrix<double, Eigen::RowMajor> computeBoneHeatWeights(
    const Points& V, const Triangles& F, const Joints& joints, const BoneHeatOptions& options) {
  const int nv = static_cast<int>(V.rows());
  const int nj = static_cast<int>(joints.names.size());
  if (joints.rest.rows() != nj || static_cast<int>(joints.parents.size()) != nj)
    throw Error("skinning: joint names, parents and positions disagree in count");
  auto skinned = [&](int j) { return options.skinned.empty() || options.skinned[j]; };

  std::vector<Segment> segments;
  for (int j = 0; j < nj; ++j) {
    if (!skinned(j)) continue;
    const Vec3 a = joints.rest.row(j).transpose();
    bool hasChild = false;
    for (int c = 0; c < nj; ++c)
      if (joints.parents[c] == j) {
        segments.push_back({a, joints.rest.row(c).transpose(), j});
        hasChild |= skinned(c);
      }
    if (!hasChild && options.tips.rows() == nj && options.tips.row(j).allFinite())
      segments.push_back({a, options.tips.row(j).transpose(), j});
    if (segments.empty() || segments.back().joint != j) segments.push_back({a, a, j});
  }

  for (const auto& [j, end] : options.extraBones)
    if (j >= 0 && j < nj && skinned(j)) segments.push_back({joints.rest.row(j).transpose(), end, j});

  // Nearest visible bone of every vertex.
  const TriangleBvh bvh(V, F);
  Eigen::VectorXd H = Eigen::VectorXd::Zero(nv);
  std::vector<Eigen::Triplet<double>> pTriplets;
  std::vector<std::pair<double, int>> order(segments.size());
  std::vector<Vec3> closest(segments.size());
  for (int v = 0; v < nv; ++v) {
    const Vec3 p = V.row(v).transpose();
    for (size_t s = 0; s < segments.size(); ++s)
      order[s] = {distanceToSegment(p, segments[s], &closest[s]), static_cast<int>(s)};
    std::sort(order.begin(), order.end());
    for (const auto& [d, s] : order) {
      if (d <= 0 || !bvh.segmentHits(p, closest[s], 1e-4)) {
        const double dd = std::max(d, 1e-6);
        H[v] = options.heat / (dd * dd);
        pTriplets.emplace_back(v, segments[s].joint, 1.0);
        break;
      }
    }
  }

  Eigen::SparseMatrix<double> K;
  Eigen::VectorXd area;
  cotanStiffness(V, F, K, area);
  const Eigen::VectorXd MH = area.cwiseProduct(H);
  Eigen::SparseMatrix<double> A = K;
  for (int v = 0; v < nv; ++v) A.coeffRef(v, v) += MH[v];
  Eigen::CholmodSimplicialLDLT<Eigen::SparseMatrix<double>> solver(A);
  if (solver.info() != Eigen::Success)
    throw Error("skinning: the bone-heat system could not be factorised (is the mesh closed?)");
  Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(nv, nj);
  for (const auto& t : pTriplets) rhs(t.row(), t.col()) = MH[t.row()];
  Eigen::MatrixXd W = solver.solve(rhs);
  if (options.smoothing_m > 0) {
    Eigen::SparseMatrix<double> S = options.smoothing_m * options.smoothing_m * K;
    for (int v = 0; v < nv; ++v) S.coeffRef(v, v) += area[v];
    Eigen::CholmodSimplicialLDLT<Eigen::SparseMatrix<double>> smoother(S);
    if (smoother.info() != Eigen::Success)
      throw Error("skinning: the weight-smoothing system could not be factorised");
    W = smoother.solve(area.asDiagonal() * W.cwiseMax(0.0));
  }

  // Small weights are removed by a soft threshold, w -> max(w - minWeight, 0), which is
  // continuous in w: a hard cut would make neighbouring vertices jump between influence sets.
  std::vector<Eigen::Triplet<double>> wt;
  std::vector<std::pair<double, int>> row(nj);
  for (int v = 0; v < nv; ++v) {
    for (int j = 0; j < nj; ++j) row[j] = {-std::max(W(v, j) - options.minWeight, 0.0), j};
    const int keep = std::min(options.maxInfluences, nj);
    std::partial_sort(row.begin(), row.begin() + keep, row.end());
    double sum = 0;
    for (int k = 0; k < keep; ++k) sum -= row[k].first;
    if (!(sum > 0)) {  // every weight under the threshold: keep the largest alone
      int best = 0;
      W.row(v).maxCoeff(&best);
      wt.emplace_back(v, best, 1.0);
      continue;
    }
    for (int k = 0; k < keep; ++k)
      if (row[k].first < 0) wt.emplace_back(v, row[k].second, -row[k].first / sum);
  }
  Eigen::SparseMatrix<double, Eigen::RowMajor> out(nv, nj);
  out.setFromTriplets(wt.begin(), wt.end());
  return out;
}

void setTwistJoints(SkinningRig& rig, const Points& restV, const std::vector<std::string>& names) {
  const int nj = static_cast<int>(rig.joints.names.size());
  rig.twistChild.assign(nj, -1);
  for (const auto& name : names) {
    const auto it = std::find(rig.joints.names.begin(), rig.joints.names.end(), name);
    if (it == rig.joints.names.end()) continue;
    const int j = static_cast<int>(it - rig.joints.names.begin());
    for (int c = 0; c < nj; ++c)
      if (rig.joints.parents[c] == j) {
        rig.twistChild[j] = c;
        break;
      }
  }
  rig.twistFraction = rig.weights;
  for (int v = 0; v < rig.twistFraction.outerSize(); ++v)
    for (Eigen::SparseMatrix<double, Eigen::RowMajor>::InnerIterator it(rig.twistFraction, v); it;
         ++it) {
      const int j = static_cast<int>(it.col()), c = rig.twistChild[j];
      if (c < 0) {
        it.valueRef() = 0;
        continue;
      }
      const Vec3 a = rig.joints.rest.row(j).transpose(), b = rig.joints.rest.row(c).transpose();
      const Vec3 p = restV.row(v).transpose();
      // A smooth ramp (C1 at both ends), so the twist rate has no kink where it starts.
      const double t = std::clamp((p - a).dot(b - a) / (b - a).squaredNorm(), 0.0, 1.0);
      it.valueRef() = t * t * (3.0 - 2.0 * t);
    }
}

void skeletonTransforms(const Joints& joints, const SkeletonPose& pose,
                        std::vector<Eigen::Matrix3d>& R, std::vector<Eigen::Vector3d>& t) {
  const int nj = static_cast<int>(joints.names.size());
  if (static_cast<int>(pose.local.size()) != nj)
    throw Error("pose has " + std::to_string(pose.local.size()) +
                " joint rotations, the skeleton " + std::to_string(nj));
  R.resize(nj);
  t.resize(nj);
  for (int j = 0; j < nj; ++j) {
    const Vec3 c = joints.rest.row(j).transpose();
    const int p = joints.parents[j];
    // Where the joint goes, then rotate about it: x' = R (x - c) + posed(c).
    const Vec3 posed = p < 0 ? Vec3(c + pose.rootTranslation) : Vec3(R[p] * c + t[p]);
    R[j] = p < 0 ? pose.local[j] : Eigen::Matrix3d(R[p] * pose.local[j]);
    t[j] = posed - R[j] * c;
  }
}

Points posedJoints(const Joints& joints, const SkeletonPose& pose) {
  std::vector<Eigen::Matrix3d> R;
  std::vector<Eigen::Vector3d> t;
  skeletonTransforms(joints, pose, R, t);
  Points out(joints.rest.rows(), 3);
  for (Eigen::Index j = 0; j < out.rows(); ++j)
    out.row(j) = (R[j] * joints.rest.row(j).transpose() + t[j]).transpose();
  return out;
}

namespace {

/// A unit dual quaternion (real part r, dual part d) of the rigid map x -> R x + t.
struct DualQuat {
  Eigen::Quaterniond r, d;
};

DualQuat toDualQuat(const Eigen::Matrix3d& R, const Vec3& t) {
  DualQuat q;
  q.r = Eigen::Quaterniond(R).normalized();
  const Eigen::Quaterniond tq(0, t.x(), t.y(), t.z());
  q.d = tq * q.r;
  q.d.coeffs() *= 0.5;
  return q;
}

}  // namespace

Points linearBlendSkin(const SkinningRig& rig, const Points& restV, const SkeletonPose& pose) {
  std::vector<Eigen::Matrix3d> R;
  std::vector<Vec3> t;
  skeletonTransforms(rig.joints, pose, R, t);
  Points out = Points::Zero(restV.rows(), 3);
  for (int v = 0; v < rig.weights.outerSize(); ++v) {
    const Vec3 x = restV.row(v).transpose();
    Vec3 y = Vec3::Zero();
    for (Eigen::SparseMatrix<double, Eigen::RowMajor>::InnerIterator it(rig.weights, v); it; ++it)
      y += it.value() * (R[static_cast<std::size_t>(it.col())] * x + t[static_cast<std::size_t>(it.col())]);
    out.row(v) = y.transpose();
  }
  return out;
}

Points skinMesh(const SkinningRig& rig, const Points& restV, const SkeletonPose& pose) {
  const Joints& J = rig.joints;
  const int nj = static_cast<int>(J.names.size());
  std::vector<Eigen::Matrix3d> R;
  std::vector<Vec3> t;
  skeletonTransforms(J, pose, R, t);
  std::vector<DualQuat> dq(nj);
  for (int j = 0; j < nj; ++j) dq[j] = toDualQuat(R[j], t[j]);

  // Swing / twist split of the twisting joints: local = swing * twist(angle about axis).
  struct Twist {
    Eigen::Matrix3d parentSwing;  // R_parent * swing
    Vec3 axis, posedJoint, restJoint;
    double angle = 0;
  };
  std::vector<Twist> twist(nj);
  const bool anyTwist = !rig.twistChild.empty();
  for (int j = 0; anyTwist && j < nj; ++j) {
    const int c = rig.twistChild[j];
    if (c < 0) continue;
    Twist& w = twist[j];
    w.restJoint = J.rest.row(j).transpose();
    w.axis = (J.rest.row(c).transpose() - w.restJoint).normalized();
    const Eigen::Quaterniond q(pose.local[j]);
    const double along = q.vec().dot(w.axis);
    w.angle = 2.0 * std::atan2(along, q.w());
    const Eigen::Matrix3d twistR = Eigen::AngleAxisd(w.angle, w.axis).toRotationMatrix();
    const Eigen::Matrix3d swing = pose.local[j] * twistR.transpose();
    const int p = J.parents[j];
    w.parentSwing = p < 0 ? swing : Eigen::Matrix3d(R[p] * swing);
    w.posedJoint = R[j] * w.restJoint + t[j];
  }

  Points out(restV.rows(), 3);
  for (int v = 0; v < rig.weights.outerSize(); ++v) {
    Eigen::Quaterniond br(0, 0, 0, 0), bd(0, 0, 0, 0), pivot(1, 0, 0, 0);
    bool first = true;
    Eigen::SparseMatrix<double, Eigen::RowMajor>::InnerIterator tf(rig.twistFraction, v);
    for (Eigen::SparseMatrix<double, Eigen::RowMajor>::InnerIterator it(rig.weights, v); it; ++it) {
      const int j = static_cast<int>(it.col());
      DualQuat q = dq[j];
      if (anyTwist && rig.twistChild[j] >= 0) {
        while (tf && tf.col() < it.col()) ++tf;
        const double frac = tf && tf.col() == it.col() ? tf.value() : 1.0;
        const Twist& w = twist[j];
        const Eigen::Matrix3d Rv =
            w.parentSwing * Eigen::AngleAxisd(frac * w.angle, w.axis).toRotationMatrix();
        q = toDualQuat(Rv, w.posedJoint - Rv * w.restJoint);
      }
      if (first) {
        pivot = q.r;
        first = false;
      }
      const double s = pivot.dot(q.r) < 0 ? -it.value() : it.value();
      br.coeffs() += s * q.r.coeffs();
      bd.coeffs() += s * q.d.coeffs();
    }
    const double n = br.norm();
    br.coeffs() /= n;
    bd.coeffs() /= n;
    const Vec3 x = restV.row(v).transpose();
    // Rotation of x by br, plus the translation 2 (bd * conj(br)).vec().
    const Eigen::Quaterniond tq = bd * br.conjugate();
    out.row(v) = (br * x + 2.0 * tq.vec()).transpose();
  }
  return out;
}

}  // namespace panoman
