#include "core/solve/animation.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <nlohmann/json.hpp>

#include "core/base/error.h"
#include "core/rig/fold_free.h"
#include "core/rig/retarget.h"

namespace panoman {
namespace {

Eigen::Matrix3d slerp(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b, double s) {
  return Eigen::Quaterniond(a).slerp(s, Eigen::Quaterniond(b)).normalized().toRotationMatrix();
}

int parseFrame(const std::string& text, const std::string& what) {
  const bool digits =
      !text.empty() && text.size() < 10 &&
      std::all_of(text.begin(), text.end(), [](char c) { return c >= '0' && c <= '9'; });
  if (!digits) throw Error(what + ": '" + text + "' is not a frame number (0, 1, ...)");
  return std::stoi(text);
}

}  // namespace

void parseFrameRange(const std::string& text, const std::string& what, ClipOptions& options) {
  const auto colon = text.find(':');
  if (colon == std::string::npos || text.find(':', colon + 1) != std::string::npos)
    throw Error(what + ": '" + text + "' is not A:B (frames A to B, B excluded)");
  const std::string a = text.substr(0, colon), b = text.substr(colon + 1);
  options.first = a.empty() ? 0 : parseFrame(a, what);
  options.end = b.empty() ? -1 : parseFrame(b, what);
  if (options.end >= 0 && options.end <= options.first)
    throw Error(what + ": '" + text + "' is empty (B must be after A)");
}

Clip retargetClip(const BvhMotion& motion, const Joints& joints, const std::string& source,
                  const ClipOptions& o) {
  const int n = motion.frameCount();
  const int end = o.end < 0 ? n : o.end;
  if (o.first < 0 || o.first >= n || end > n || end <= o.first)
    throw Error(source + ": frames " + std::to_string(o.first) + ":" + std::to_string(end) +
                " are not within the clip's " + std::to_string(n) +
                " frames (0:" + std::to_string(n) + ")");
  const double rate = 1.0 / motion.frameTime_s;
  const double fps = o.fps == 0 ? rate : o.fps;
  if (!std::isfinite(fps) || fps <= 0)
    throw Error("--fps: must be a positive number of frames per second");
  const Retargeter retarget(motion, joints, retargetMapFor(motion, source), source,
                            bvhAxesFor(motion));
  Clip clip;
  clip.fps = fps;
  // The BVH frames the output touches, retargeted once each.
  std::vector<SkeletonPose> poses;
  std::vector<Eigen::Matrix3d> roots;
  std::vector<Eigen::Vector3d> positions;
  for (int f = o.first; f < end; ++f) {
    poses.push_back(retarget.pose(f));
    roots.push_back(o.rootMotion ? retarget.rootRotation(f) : Eigen::Matrix3d::Identity());
    positions.push_back(o.rootMotion ? retarget.rootPosition(f) : Eigen::Vector3d::Zero());
  }
  const double last = end - 1 - o.first;  // in frames from `first`
  std::vector<Eigen::RowVector3d> travel;
  for (int k = 0;; ++k) {
    const double at = k * rate / fps;
    if (at > last + 1e-9) break;
    const int i = std::min(static_cast<int>(std::floor(at)), static_cast<int>(last));
    const int j = std::min(i + 1, static_cast<int>(last));
    const double s = std::clamp(at - i, 0.0, 1.0);
    SkeletonPose p;
    p.local.resize(joints.names.size());
    for (std::size_t q = 0; q < p.local.size(); ++q)
      p.local[q] = slerp(poses[static_cast<std::size_t>(i)].local[q],
                         poses[static_cast<std::size_t>(j)].local[q], s);
    clip.poses.push_back(std::move(p));
    clip.sourceFrame.push_back(o.first + at);
    clip.rootRotation.push_back(
        slerp(roots[static_cast<std::size_t>(i)], roots[static_cast<std::size_t>(j)], s));
    const Eigen::Vector3d x = (1 - s) * positions[static_cast<std::size_t>(i)] +
                              s * positions[static_cast<std::size_t>(j)];
    travel.push_back(x.transpose());
  }
  clip.rootTravel.resize(static_cast<Eigen::Index>(travel.size()), 3);
  for (std::size_t k = 0; k < travel.size(); ++k)
    clip.rootTravel.row(static_cast<Eigen::Index>(k)) = travel[k] - travel[0];
  return clip;
}

GlbOptions animationGlb(const Points& rest, const std::vector<Points>& frames, const Clip& clip,
                        const Eigen::Vector3d& pivot, double tolerance_m,
                        const BodyDressing* dressing, AnimationStats* stats) {
  const std::size_t nk = frames.size();
  if (nk == 0 || nk != clip.poses.size())
    throw Error("animation: " + std::to_string(nk) + " meshes for " +
                std::to_string(clip.poses.size()) + " frames");
  GlbOptions o;
  // Target k: the change from what the file holds for frame k - 1 to frame k, without the
  // vertices that move by at most the tolerance (they carry over to the next change).
  Points held = rest;
  std::vector<EyePlacement> eyes;  // per frame, of the body as the file holds it
  double moved = 0, worst = 0;
  char name[32];
  for (std::size_t k = 0; k < nk; ++k) {
    if (frames[k].rows() != rest.rows())
      throw Error("animation: frame " + std::to_string(k) + " has another vertex count");
    Points change = frames[k] - held;
    int kept = 0;
    for (Eigen::Index v = 0; v < change.rows(); ++v) {
      if (tolerance_m > 0 && change.row(v).cwiseAbs().maxCoeff() <= tolerance_m)
        change.row(v).setZero();
      else
        ++kept;
    }
    held += change;
    if (dressing != nullptr) eyes.push_back(eyePlacementOf(*dressing, held));
    worst = std::max(worst, (frames[k] - held).rowwise().norm().maxCoeff());
    moved += static_cast<double>(kept) / static_cast<double>(rest.rows());
    std::snprintf(name, sizeof name, "frame.%04zu", k);
    o.morphTargets.emplace_back(name, rest + change);
  }
  o.sparseTolerance_m = 0;  // the zeroed rows are exactly 0: stored sparse when it pays
  GlbAnimation a;
  a.name = "clip";
  a.morphWeights =
      Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(nk), static_cast<Eigen::Index>(nk));
  for (std::size_t k = 0; k < nk; ++k) {
    a.times_s.push_back(static_cast<double>(k) / clip.fps);
    for (std::size_t t = 0; t <= k; ++t)
      a.morphWeights(static_cast<Eigen::Index>(k), static_cast<Eigen::Index>(t)) = 1;
  }
  // The body node: x' = R (x - pivot) + pivot + travel, i.e. rotation R, translation
  // pivot + travel - R pivot.
  bool rooted = false;
  for (std::size_t k = 0; k < nk; ++k)
    rooted = rooted || !clip.rootRotation[k].isIdentity(1e-12) ||
             clip.rootTravel.row(static_cast<Eigen::Index>(k)).norm() > 0;
  if (rooted) {
    a.rootTranslation.resize(static_cast<Eigen::Index>(nk), 3);
    for (std::size_t k = 0; k < nk; ++k) {
      const Eigen::Matrix3d& R = clip.rootRotation[k];
      a.bodyRotation.emplace_back(R);
      a.rootTranslation.row(static_cast<Eigen::Index>(k)) =
          (pivot + clip.rootTravel.row(static_cast<Eigen::Index>(k)).transpose() - R * pivot)
              .transpose();
    }
  }
  if (dressing != nullptr) {
    // The eyes: two nodes under the body, placed at rest, keyed per frame (see the top).
    o.uv = dressing->uv;
    std::array<GlbPart, 2> nodes = eyeNodes(*dressing, eyePlacementOf(*dressing, rest));
    for (std::size_t s = 0; s < nodes.size(); ++s) {
      o.parts.push_back(std::move(nodes[s]));
      GlbNodeKeys keys;
      keys.translation.resize(static_cast<Eigen::Index>(nk), 3);
      for (std::size_t k = 0; k < nk; ++k) {
        keys.translation.row(static_cast<Eigen::Index>(k)) = eyes[k].centre[s].transpose();
        keys.rotation.emplace_back(Eigen::Quaterniond(eyes[k].rotation).normalized());
        keys.scale.push_back(eyes[k].scale);
      }
      a.partKeys.push_back(std::move(keys));
    }
  }
  o.animation = std::move(a);
  nlohmann::json extras = {{"fps", clip.fps}, {"sourceFrames", clip.sourceFrame}};
  o.bodyExtrasJson = extras.dump();
  if (stats != nullptr) {
    stats->frames = static_cast<int>(nk);
    stats->movedFraction = moved / static_cast<double>(nk);
    stats->maxError_m = worst;
  }
  return o;
}

int foldedEdges(const Topology& topo, const Points& rest, const Points& pose) {
  return static_cast<int>(foldedEdgeList(topo, rest, pose).size());
}

}  // namespace panoman
