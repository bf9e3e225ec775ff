#include "core/rig/face_units.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <nlohmann/json.hpp>

#include "core/base/error.h"
#include "core/io/bvh.h"
#include "core/io/file_bytes.h"

namespace panoman {
namespace {

std::string swapSides(const std::string& s, const std::string& a, const std::string& b) {
  std::string out;
  for (std::size_t i = 0; i < s.size();) {
    if (s.compare(i, a.size(), a) == 0) {
      out += b;
      i += a.size();
    } else if (s.compare(i, b.size(), b) == 0) {
      out += a;
      i += b.size();
    } else {
      out += s[i++];
    }
  }
  return out;
}

int indexIn(const std::vector<std::string>& names, const std::string& name) {
  const auto it = std::find(names.begin(), names.end(), name);
  return it == names.end() ? -1 : static_cast<int>(it - names.begin());
}

Eigen::Vector3d axisAngle(const Eigen::Matrix3d& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.angle() * aa.axis();
}

Eigen::Matrix3d rotationOf(const Eigen::Vector3d& w) {
  const double a = w.norm();
  if (a < 1e-12) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(a, w / a).toRotationMatrix();
}

}  // namespace

const std::vector<std::string>& expressionUnitTypes() {
  static const std::vector<std::string> names = {
      "eye-left-closure",        "eye-left-opened-up",   "eye-right-closure",
      "eye-right-opened-up",     "eyebrows-left-down",   "eyebrows-left-inner-up",
      "eyebrows-left-up",        "eyebrows-right-down",  "eyebrows-right-inner-up",
      "eyebrows-right-up",       "mouth-compression",    "mouth-depression",
      "mouth-elevation",         "mouth-open",           "mouth-parling",
      "mouth-part-later",        "mouth-protusion",      "mouth-retraction",
      "mouth-upward-retraction", "neck-platysma",        "nose-compression",
      "nose-depression",         "nose-left-dilatation", "nose-right-dilatation"};
  return names;
}

const std::vector<std::string>& expressionUnitSets() {
  static const std::vector<std::string> names = {"african", "asian"};
  return names;
}

const std::vector<std::string>& facePoseUnitNames() {
  static const std::vector<std::string> names = {"LeftBrowDown",
                                                 "RightBrowDown",
                                                 "LeftOuterBrowUp",
                                                 "RightOuterBrowUp",
                                                 "LeftInnerBrowUp",
                                                 "RightInnerBrowUp",
                                                 "NoseWrinkler",
                                                 "LeftUpperLidOpen",
                                                 "RightUpperLidOpen",
                                                 "LeftUpperLidClosed",
                                                 "RightUpperLidClosed",
                                                 "LeftLowerLidUp",
                                                 "RightLowerLidUp",
                                                 "LeftEyeDown",
                                                 "RightEyeDown",
                                                 "LeftEyeUp",
                                                 "RightEyeUp",
                                                 "LeftEyeturnRight",
                                                 "RightEyeturnRight",
                                                 "LeftEyeturnLeft",
                                                 "RightEyeturnLeft",
                                                 "LeftCheekUp",
                                                 "RightCheekUp",
                                                 "CheeksPump",
                                                 "CheeksSuck",
                                                 "NasolabialDeepener",
                                                 "ChinLeft",
                                                 "ChinRight",
                                                 "ChinDown",
                                                 "ChinForward",
                                                 "lowerLipUp",
                                                 "lowerLipDown",
                                                 "lowerLipBackward",
                                                 "lowerLipForward",
                                                 "UpperLipUp",
                                                 "UpperLipBackward",
                                                 "UpperLipForward",
                                                 "UpperLipStretched",
                                                 "JawDrop",
                                                 "JawDropStretched",
                                                 "LipsKiss",
                                                 "MouthMoveLeft",
                                                 "MouthMoveRight",
                                                 "MouthLeftPullUp",
                                                 "MouthRightPullUp",
                                                 "MouthLeftPullSide",
                                                 "MouthRightPullSide",
                                                 "MouthLeftPullDown",
                                                 "MouthRightPullDown",
                                                 "MouthLeftPlatysma",
                                                 "MouthRightPlatysma"};
  return names;
}

std::string mirroredFaceUnitName(const std::string& name) {
  return swapSides(swapSides(name, "left", "right"), "Left", "Right");
}

std::vector<std::string> parseFacePoseUnitFrames(std::string_view text, const std::string& source) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw Error(source + ": not valid JSON (" + e.what() + ")");
  }
  if (!j.is_object()) throw Error(source + ": expected a JSON object");
  const auto it = j.find("framemapping");
  if (it == j.end() || !it->is_array()) throw Error(source + ": no \"framemapping\" array");
  std::vector<std::string> frames;
  for (const auto& f : *it) {
    if (!f.is_string()) throw Error(source + ": framemapping holds a non-string entry");
    std::string name = f.get<std::string>();
    name.erase(name.find_last_not_of(" \t") + 1);
    if (name.empty()) throw Error(source + ": framemapping holds an empty name");
    if (indexIn(frames, name) >= 0) throw Error(source + ": frame " + name + " named twice");
    frames.push_back(std::move(name));
  }
  if (indexIn(frames, "Rest") < 0) throw Error(source + ": framemapping has no Rest frame");
  return frames;
}

std::vector<std::string> faceUnitColumnNames() {
  std::vector<std::string> out;
  for (const auto& t : expressionUnitTypes()) out.push_back("unit." + t);
  for (const auto& p : facePoseUnitNames()) out.push_back("poseunit." + p);
  return out;
}

std::vector<int> faceUnitColumnMirror() {
  std::vector<int> out;
  const auto& types = expressionUnitTypes();
  const auto& poses = facePoseUnitNames();
  for (const auto& t : types) out.push_back(indexIn(types, mirroredFaceUnitName(t)));
  for (const auto& p : poses)
    out.push_back(static_cast<int>(types.size()) + indexIn(poses, mirroredFaceUnitName(p)));
  return out;
}

std::vector<double> FaceMix::columns() const {
  const int nt = static_cast<int>(expressionUnitTypes().size());
  const int np = static_cast<int>(facePoseUnitNames().size());
  std::vector<double> out(static_cast<std::size_t>(nt + np), 0.0);
  const std::vector<int> mirror = faceUnitColumnMirror();
  for (int k = 0; k < nt + np; ++k) {
    const double w = k < nt ? (k < units.size() ? units[k] : 0.0)
                            : (k - nt < poseUnits.size() ? poseUnits[k - nt] : 0.0);
    out[static_cast<std::size_t>(mirrored ? mirror[static_cast<std::size_t>(k)] : k)] += w;
  }
  return out;
}

FaceUnits::FaceUnits(const MakeHumanAssets& mh) : nv_(kMhBodyVertexCount) {
  // Expression units: decimetres on base.obj, the template's first kMhBodyVertexCount vertices.
  for (const auto& set : expressionUnitSets()) {
    std::vector<Points> row;
    for (const auto& type : expressionUnitTypes()) {
      const std::string name = "expression/units/" + set + "/" + type;
      const auto it = mh.targets.find(name);
      if (it == mh.targets.end())
        throw Error(mh.path("targets.npz") + ": no target " + name +
                    " (rerun `panoman import-makehuman`)");
      Points D = Points::Zero(nv_, 3);
      const MhTarget& t = it->second;
      for (std::size_t i = 0; i < t.indices.size(); ++i)
        if (t.indices[i] < nv_)
          D.row(t.indices[i]) = 0.1 * t.offsets.row(static_cast<Eigen::Index>(i)).cast<double>();
      row.push_back(std::move(D));
    }
    units_.push_back(std::move(row));
  }

  // Bones in parent-first order, their head joints' vertices.
  const MhSkeleton& sk = mh.skeleton;
  const int nb = static_cast<int>(sk.bones.size());
  parents_.resize(static_cast<std::size_t>(nb));
  for (int b = 0; b < nb; ++b) {
    parents_[static_cast<std::size_t>(b)] = sk.bones[static_cast<std::size_t>(b)].parentIndex;
    headVertices_.push_back(sk.joints.at(sk.bones[static_cast<std::size_t>(b)].head));
  }
  std::vector<char> placed(static_cast<std::size_t>(nb), 0);
  while (static_cast<int>(order_.size()) < nb) {
    for (int b = 0; b < nb; ++b) {
      const int p = parents_[static_cast<std::size_t>(b)];
      if (placed[static_cast<std::size_t>(b)] || (p >= 0 && !placed[static_cast<std::size_t>(p)]))
        continue;
      placed[static_cast<std::size_t>(b)] = 1;
      order_.push_back(b);
    }
  }

  // Skin weights of the body vertices, normalised per vertex.
  std::vector<Eigen::Triplet<double>> trip;
  Eigen::VectorXd sum = Eigen::VectorXd::Zero(nv_);
  for (const auto& [bone, pairs] : mh.weights.bones) {
    const int b = sk.boneIndex(bone);
    if (b < 0)
      throw Error(mh.path("rigs/default_weights.mhw") + ": bone " + bone +
                  " is not in the skeleton");
    for (const auto& [v, w] : pairs)
      if (v < nv_ && w > 0) {
        trip.emplace_back(v, b, w);
        sum[v] += w;
      }
  }
  for (auto& t : trip) t = Eigen::Triplet<double>(t.row(), t.col(), t.value() / sum[t.row()]);
  weights_.resize(nv_, nb);
  weights_.setFromTriplets(trip.begin(), trip.end());

  // Pose units: each frame's local rotations relative to the Rest frame, in the template's axes.
  const std::string bvhPath = mh.path("poseunits/face-poseunits.bvh");
  const std::string jsonPath = mh.path("poseunits/face-poseunits.json");
  const BvhMotion motion = mhBvhToYUpMetres(readBvh(bvhPath));
  const std::vector<std::string> frames =
      parseFacePoseUnitFrames(readFileBytes(jsonPath, "a face pose unit .json file"), jsonPath);
  const int rest = indexIn(frames, "Rest");
  std::vector<int> boneOfJoint;
  for (const BvhJoint& jt : motion.joints) boneOfJoint.push_back(sk.boneIndex(jt.name));
  for (const std::string& unit : facePoseUnitNames()) {
    const int f = indexIn(frames, unit);
    if (f < 0 || f >= motion.frameCount())
      throw Error(jsonPath + ": pose unit " + unit + " has no frame in " + bvhPath);
    Eigen::MatrixXd rot = Eigen::MatrixXd::Zero(nb, 3);
    for (int j = 0; j < static_cast<int>(motion.joints.size()); ++j) {
      const int b = boneOfJoint[static_cast<std::size_t>(j)];
      if (b < 0) continue;
      const Eigen::Matrix3d R =
          localRotation(motion, f, j) * localRotation(motion, rest, j).transpose();
      const Eigen::Vector3d w = axisAngle(R);
      if (w.norm() > 1e-6) rot.row(b) = w.transpose();
    }
    rotations_.push_back(std::move(rot));
  }
}

Points FaceUnits::boneHeads(const Points& all) const {
  Points H(static_cast<Eigen::Index>(headVertices_.size()), 3);
  for (std::size_t b = 0; b < headVertices_.size(); ++b) {
    Eigen::RowVector3d c = Eigen::RowVector3d::Zero();
    for (int v : headVertices_[b]) {
      if (v >= all.rows())
        throw Error("FaceUnits::boneHeads: vertex " + std::to_string(v) + " beyond the mesh");
      c += all.row(v);
    }
    H.row(static_cast<Eigen::Index>(b)) = c / static_cast<double>(headVertices_[b].size());
  }
  return H;
}

Points FaceUnits::posed(const Eigen::VectorXd& weights, const Points& rest,
                        const Points& heads) const {
  const int nb = static_cast<int>(parents_.size());
  Eigen::MatrixXd local = Eigen::MatrixXd::Zero(nb, 3);
  for (int u = 0; u < static_cast<int>(rotations_.size()) && u < weights.size(); ++u)
    if (weights[u] != 0) local += weights[u] * rotations_[static_cast<std::size_t>(u)];
  if (local.isZero()) return rest;
  // Forward kinematics about the person's bone heads: a child's head turns with its parent.
  std::vector<Eigen::Matrix3d> R(static_cast<std::size_t>(nb));
  Points moved(nb, 3);
  std::vector<char> turns(static_cast<std::size_t>(nb), 0);
  for (int b : order_) {
    const int p = parents_[static_cast<std::size_t>(b)];
    const Eigen::Matrix3d Rl = rotationOf(local.row(b).transpose());
    const auto sb = static_cast<std::size_t>(b);
    if (p < 0) {
      R[sb] = Rl;
      moved.row(b) = heads.row(b);
    } else {
      const auto sp = static_cast<std::size_t>(p);
      R[sb] = R[sp] * Rl;
      moved.row(b) = moved.row(p) + (R[sp] * (heads.row(b) - heads.row(p)).transpose()).transpose();
    }
    turns[sb] = (p >= 0 && turns[static_cast<std::size_t>(p)]) || !local.row(b).isZero();
  }
  Points V = rest;
  for (int v = 0; v < nv_; ++v) {
    bool any = false;
    for (Eigen::SparseMatrix<double, Eigen::RowMajor>::InnerIterator it(weights_, v); it; ++it)
      any |= turns[static_cast<std::size_t>(it.col())] != 0;
    if (!any) continue;
    Eigen::RowVector3d x = Eigen::RowVector3d::Zero();
    for (Eigen::SparseMatrix<double, Eigen::RowMajor>::InnerIterator it(weights_, v); it; ++it) {
      const int b = static_cast<int>(it.col());
      x +=
          it.value() *
          (moved.row(b) +
           (R[static_cast<std::size_t>(b)] * (rest.row(v) - heads.row(b)).transpose()).transpose());
    }
    V.row(v) = x;
  }
  return V;
}

Points FaceUnits::apply(const FaceMix& mix, const Points& rest, const Points& heads,
                        const std::vector<int>& mirror) const {
  Points V = rest;
  const auto& set = units_.at(static_cast<std::size_t>(mix.set));
  for (int t = 0; t < mix.units.size() && t < static_cast<int>(set.size()); ++t)
    if (mix.units[t] != 0) V += mix.units[t] * set[static_cast<std::size_t>(t)];
  V = posed(mix.poseUnits, V, heads);
  if (mix.mirrored) V = mirroredDisplacement(rest, V, mirror);
  return V;
}

Points mirroredDisplacement(const Points& rest, const Points& V, const std::vector<int>& mirror) {
  if (static_cast<Eigen::Index>(mirror.size()) != rest.rows())
    throw Error("mirroredDisplacement: the mirror map does not fit the mesh");
  Points out = rest;
  for (Eigen::Index v = 0; v < rest.rows(); ++v) {
    const Eigen::Index m = mirror[static_cast<std::size_t>(v)];
    Eigen::RowVector3d d = V.row(m) - rest.row(m);
    d.x() = -d.x();
    out.row(v) += d;
  }
  return out;
}

}  // namespace panoman
