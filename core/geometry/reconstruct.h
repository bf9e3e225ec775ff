#pragma once
// g: vertex positions from a rest mesh and RL / RA vectors (paper Appendix A, after Wang et al.
// 2017). Connection maps from five edge lengths and one dihedral angle, triangle frames in least
// squares with one frame fixed, orthonormalisation, edge vectors, a Poisson solve with one vertex
// fixed.
//
// The frame solve. Appendix A states it as
//     argmin_{R_t rotations} sum_e || R_f0(e) Q_e - R_f1(e) ||_F^2,  R_0 fixed,
// and its matrix depends on the connection maps, so it cannot be factorised once. We solve that
// constrained problem directly: frames propagated along a breadth-first spanning tree of the
// face graph are its exact minimiser when some mesh realises the RL / RA (every G_e = R_f0 Q_e
// R_f1^T is then I), and otherwise a start from which nonlinear conjugate gradients on the
// rotations converge in a few steps, preconditioned by the scalar face-graph Laplacian — the
// energy's exact Hessian at a realisable input — which depends only on the topology and is
// factorised once. The frames stay rotations throughout, so the orthonormalisation step of the
// linear formulation only removes rounding drift. Everything that depends only on the topology
// or the rest shape is computed in the constructor.

#include <Eigen/Core>
#include <functional>
#include <memory>

#include "core/geometry/mesh.h"
#include "core/geometry/rla.h"
#include "core/geometry/topology.h"

namespace panoman {

/// Wall-clock parts of the last reconstruction (ms) and how the frame solve went.
struct ReconstructTimings {
  double connection_ms = 0;   ///< target triangles and connection maps Q_e
  double frames_ms = 0;       ///< tree propagation and nonlinear CG for the frames
  double orthonormal_ms = 0;  ///< nearest rotation of each frame (rounding drift)
  double poisson_ms = 0;      ///< edge vectors and the position solve
  double total_ms = 0;
  int frame_iterations = 0;   ///< nonlinear CG steps of the frame solve
  double frame_residual = 0;  ///< final max-abs gradient of the frame energy
  bool warm_start = false;    ///< the frame solve started from the previous call's frames
};

struct ReconstructorOptions {
  int maxFrameIterations = 200;  ///< nonlinear CG step cap for inconsistent input
  double frameTolerance = 1e-9;  ///< stop when the frame-energy gradient's max-abs is below
  /// 1 or 2: with 2, a helper thread of the reconstructor takes half of every per-edge and
  /// per-face loop (for the interactive paths; leave 1 where callers already run one g per core).
  /// The result does not depend on it: both split each loop at the same place.
  int threads = 1;
  /// Start the frame solve from the better (lower frame energy) of the tree-propagated frames and
  /// the previous call's solved frames. For a sequence of nearby inputs (a dragged slider, an
  /// animation) the previous frames are already close to the minimiser, so the nonlinear CG
  /// needs fewer steps; the result then depends on the call history within `frameTolerance`
  /// (and, for inputs with several minimisers, may land in another one). setRest forgets them.
  bool warmStart = false;
};

/// Reusable g for one topology and rest shape (STYLE.md item 2): build once, call many times.
class Reconstructor {
 public:
  /// topo  a closed, connected mesh using every vertex (throws Error otherwise, naming `what`)
  /// rest  #V by 3 rest positions; no degenerate triangle
  /// The output is placed like the rest mesh at face 0: that face keeps its rest frame and its
  /// first corner its rest position.
  Reconstructor(const Topology& topo, const Points& rest, const ReconstructorOptions& options = {},
                const std::string& what = "rest mesh");
  ~Reconstructor();
  Reconstructor(Reconstructor&&) noexcept;
  Reconstructor& operator=(Reconstructor&&) noexcept;

  /// Replaces the rest shape (a new identity on the same topology) and keeps the factorisations
  /// and tables that depend only on the topology. Same preconditions as the constructor; on an
  /// Error the previous rest shape stays in force.
  void setRest(const Points& rest, const std::string& what = "rest mesh");

  /// rl, ra  #E RL / RA vectors against the rest shape (Eq. 1), finite
  /// Returns #V by 3 positions: the least-squares mesh, exact (up to rounding) when some mesh
  /// realises rl, ra. Target lengths are floored at 1e-6 of the rest length and impossible
  /// triangles flattened, so any finite input gives a finite mesh. Throws Error on a wrong
  /// length or a non-finite entry.
  Points reconstruct(const Eigen::VectorXd& rl, const Eigen::VectorXd& ra);
  Points reconstruct(const Rla& x) { return reconstruct(x.rl, x.ra); }

  /// body(lo, hi, part) over [0, n) in two parts split at n / 2 (part 0 then [n / 2, n) as part
  /// 1), on the caller's thread and the reconstructor's helper when options.threads is 2, one
  /// after the other otherwise: for a caller's own loops between reconstructions (the model
  /// evaluator's MLP) without a second helper thread competing for the two cores.
  void forRange(int n, const std::function<void(int lo, int hi, int part)>& body);

  const ReconstructTimings& lastTimings() const;
  const Topology& topology() const;
  const Points& rest() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// One-shot g: builds a Reconstructor and runs it once.
Points reconstruct(const Topology& topo, const Points& rest, const Rla& x);

/// Rigid motion (rotation R, translation t) minimising sum_i |R a_i + t - b_i|^2 (Kabsch).
/// Returns the points R a_i + t (a moved onto b).
Points rigidlyAligned(const Points& a, const Points& b);

/// max_i |R a_i + t - b_i| for the motion above: the distance of two meshes "up to a rigid
/// motion".
double rigidAlignedMaxError(const Points& a, const Points& b);

}  // namespace panoman
