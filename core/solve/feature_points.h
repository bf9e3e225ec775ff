#pragma once
// The 127 feature points of the Totalcapture setup (paper §6.2, Joo et al. 2018) on the model's
// skeleton and surface: 15 body joints, 70 face surface points and 42 hand points (21 per hand:
// the wrist, three joints per digit and the five fingertips). They are what `panoman eval --fit`
// fits held-out poses from.
//
//   body  pelvis, neck, head, shoulders, elbows, wrists, hips, knees, ankles (joints, through the
//         joint regressor)
//   face  the 40 face landmarks (assets/face_landmarks.json) and 30 more surface vertices spread
//         over the face by farthest-point sampling among the vertices within 2.5 cm of a landmark
//   hand  per side: the wrist and the 15 finger joints (regressor), and the fingertip vertices —
//         the vertex furthest along each distal phalanx within half a phalanx of its axis
// The wrists appear among the body joints and the hand points, as in the capture setup.
#include <string>
#include <vector>
#include "core/model/model.h"
#include "core/rig/face_landmarks.h"

namespace panoman {

struct FeaturePoint {
  std::string name;
  int joint = -1;   ///< index into model.jointNames, or -1
  int vertex = -1;  ///< vertex index, or -1 (exactly one of the two is set)
  int region = 0;   ///< kGroupBody, kGroupFace or kGroupHand
};

/// The 127 points on `model`'s skeleton and mean shape. Throws Error if a joint it needs is
/// missing from the model or a landmark is out of range.
std::vector<FeaturePoint> totalCaptureFeatures(const PanoManModel& model,
                                               const FaceLandmarks& landmarks);

/// Positions of the points on a mesh V of the model's topology (#points by 3): joints by the
/// regressor, vertices as they are.
Points featurePositions(const PanoManModel& model, const std::vector<FeaturePoint>& points,
                        const Points& V);

}  // namespace panoman
