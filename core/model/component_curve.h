#pragma once
// Reconstruction error against component count (the paper's Fig. 7), to choose a group's K from
// data. The group's samples are split: the last 10 % (at least 2) are held out, the rest are
// decomposed (core/model/sploc.h, with trainModel's settings for that group) once per count K, RL
// and RA alike. Each held-out sample's RL / RA against its own identity's rest shape (Eq. 1) is
// projected on the K components by least squares and turned back into a mesh by g on that rest
// shape (core/geometry/reconstruct.h); the error is the vertex distance to the sample after the
// rigid motion that best aligns the two (g places its output at face 0, the data is placed
// anywhere).

#include <functional>
#include <string>
#include <vector>

#include "core/geometry/mesh.h"
#include "core/geometry/topology.h"
#include "core/io/dataset.h"

namespace panoman {

struct CurveOptions {
  /// Frames given to each decomposition, evenly spaced over the training part of the group;
  /// >= 1 (all of them when there are fewer).
  int maxFrames = 600;
  int iterations = 5;  ///< SPLOC outer iterations, >= 0
  int threads = 2;     ///< >= 1
  /// Called as work advances: stage, items done, items in the stage (as TrainOptions::progress).
  std::function<void(const std::string&, int, int)> progress;
};

/// One count K of the curve.
struct CurvePoint {
  int components = 0;  ///< K, for RL and RA each
  /// Over the held-out samples: mean of the per-sample mean vertex distance (mm), and the
  /// largest single vertex distance (mm), after rigid alignment.
  double vertexMeanMm = 0, vertexMaxMm = 0;
  /// ||X - W C^T||_F / ||X||_F of the held-out RL and RA matrices X with least-squares W.
  double rlRelativeResidual = 0, raRelativeResidual = 0;
  double nonzerosPerComponent = 0;  ///< non-zero entries of a component, mean over RL and RA
  double seconds = 0;               ///< wall time of this point: both decompositions and g
};

struct ComponentCurve {
  std::string group;               ///< body, face or hand
  int samples = 0;                 ///< in the group
  int heldOut = 0;                 ///< the group's last samples, evaluated
  int frames = 0;                  ///< decomposed, out of samples - heldOut
  std::vector<CurvePoint> points;  ///< one per count, in the order asked
  double seconds = 0;              ///< wall time of the whole curve, the RL / RA included
};

/// Throws Error naming data.dir and the group unless `group` is a ModelGroup, the group has at
/// least 3 samples, `counts` is non-empty, positive and strictly increasing with its last count
/// at most the frames that would be decomposed, and the options are in range. componentCurve
/// calls it first; callers that must fail before other work (creating output folders) call it
/// themselves.
void checkComponentCurve(const Dataset& data, int group, const std::vector<int>& counts,
                         const CurveOptions& options);

/// The curve of `group` (kGroupBody, kGroupFace or kGroupHand) of `data` (loadDataset against
/// `topo`) at each of `counts`. `templateV` (topo.numVertices() by 3, m) is where the
/// decompositions measure geodesic distances, as in training. Deterministic for a given thread
/// count but for the seconds. Throws as checkComponentCurve.
ComponentCurve componentCurve(const Dataset& data, const Topology& topo, const Points& templateV,
                              int group, const std::vector<int>& counts,
                              const CurveOptions& options);

}  // namespace panoman
