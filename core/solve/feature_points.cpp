#include "core/solve/feature_points.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/base/error.h"

namespace panoman {
namespace {

using Vec3 = Eigen::Vector3d;

int jointIndex(const PanoManModel& m, const std::string& name) {
  const auto it = std::find(m.jointNames.begin(), m.jointNames.end(), name);
  if (it == m.jointNames.end())
    throw Error("feature points: the model has no joint '" + name + "'");
  return static_cast<int>(it - m.jointNames.begin());
}

}  // namespace

std::vector<FeaturePoint> totalCaptureFeatures(const PanoManModel& m, const FaceLandmarks& lm) {
  std::vector<FeaturePoint> out;
  for (const char* name : {"pelvis", "neck", "head", "shoulder_l", "shoulder_r", "elbow_l",
                           "elbow_r", "wrist_l", "wrist_r", "hip_l", "hip_r", "knee_l", "knee_r",
                           "ankle_l", "ankle_r"})
    out.push_back({name, jointIndex(m, name), -1, kGroupBody});

  // Face: the landmarks, then farthest-point samples near them.
  const Points& V = m.shapeMean;
  const int nv = m.numVertices();
  std::vector<int> chosen;
  for (const FaceLandmark& l : lm.points) {
    if (l.vertex < 0 || l.vertex >= nv)
      throw Error("feature points: face landmark '" + l.name + "' is out of range");
    out.push_back({l.name, -1, l.vertex, kGroupFace});
    chosen.push_back(l.vertex);
  }
  std::vector<int> candidates;
  for (int v = 0; v < nv; ++v) {
    for (int c : chosen)
      if ((V.row(v) - V.row(c)).norm() < 0.025) {
        candidates.push_back(v);
        break;
      }
  }
  std::vector<double> dist(candidates.size(), std::numeric_limits<double>::infinity());
  auto updateDistances = [&](int c) {
    for (std::size_t i = 0; i < candidates.size(); ++i)
      dist[i] = std::min(dist[i], (V.row(candidates[i]) - V.row(c)).norm());
  };
  for (int c : chosen) updateDistances(c);
  const int extra = 70 - static_cast<int>(chosen.size());
  for (int k = 0; k < extra && !candidates.empty(); ++k) {
    const std::size_t i = static_cast<std::size_t>(std::max_element(dist.begin(), dist.end()) - dist.begin());
    const int v = candidates[i];
    out.push_back({"face_" + std::to_string(k), -1, v, kGroupFace});
    updateDistances(v);
  }

  // Hands.
  const Points J = m.jointRegressor * V;
  for (const char* side : {"_l", "_r"}) {
    out.push_back({std::string("wrist") + side, jointIndex(m, std::string("wrist") + side), -1, kGroupHand});
    for (const char* digit : {"thumb", "index", "middle", "ring", "pinky"}) {
      for (int k = 1; k <= 3; ++k) {
        const std::string name = std::string(digit) + std::to_string(k) + side;
        out.push_back({name, jointIndex(m, name), -1, kGroupHand});
      }
      const Vec3 j2 = J.row(jointIndex(m, std::string(digit) + "2" + side)).transpose();
      const Vec3 j3 = J.row(jointIndex(m, std::string(digit) + "3" + side)).transpose();
      const double len = (j3 - j2).norm();
      const Vec3 d = (j3 - j2) / len;
      int best = -1;
      double far = 0;
      for (int v = 0; v < nv; ++v) {
        const Vec3 x = V.row(v).transpose() - j3;
        const double along = x.dot(d);
        if (along <= far || along > 2 * len) continue;
        if ((x - along * d).norm() > 0.5 * len) continue;
        far = along;
        best = v;
      }
      if (best < 0) throw Error(std::string("feature points: no fingertip found beyond ") + digit + "3" + side);
      out.push_back({std::string(digit) + "_tip" + side, -1, best, kGroupHand});
    }
  }
  return out;
}

Points featurePositions(const PanoManModel& m, const std::vector<FeaturePoint>& points, const Points& V) {
  if (V.rows() != m.numVertices()) throw Error("feature points: the mesh is not the model's");
  const Points J = m.jointRegressor * V;
  Points out(static_cast<Eigen::Index>(points.size()), 3);
  for (std::size_t i = 0; i < points.size(); ++i) {
    const FeaturePoint& p = points[i];
    out.row(static_cast<Eigen::Index>(i)) = p.joint >= 0 ? J.row(p.joint) : V.row(p.vertex);
  }
  return out;
}

}  // namespace panoman
