#pragma once
// g: vertex positions from a rest mesh and RL / RA vectors (paper Appendix A, after Wang et al.
// 2017). Connection maps from five edge lengths and one dihedral angle, triangle frames in least
// squares with one frame fixed, orthonormalisation, edge vectors, a Poisson solve with one vertex
// fixed.
//
// The frame solve: its matrix depends on the connection maps, so it cannot be factorised once.
// We change variables to R_t = S_t * R~_t, where R~ are frames propagated along a breadth-first
// spanning tree of the face graph. In S the least-squares problem
//     min sum_e || S_f0(e) G_e - S_f1(e) ||_F^2,  G_e = R~_f0 Q_e R~_f1^T,  S_root = I
// has G_e = I on every tree edge and G_e ~ I elsewhere (exactly I when the RL / RA are realised
// by a mesh), so the scalar face-graph Laplacian, factorised once per topology, is a near-perfect
// preconditioner for conjugate gradients on it. Realisable input converges in zero or one
// iteration; inconsistent input (blended components, noise) in a few more. Everything that
// depends only on the topology or the rest shape is computed in the constructor.

#include <Eigen/Core>

#include <memory>

#include "core/mesh.h"
#include "core/rla.h"
#include "core/topology.h"

namespace panoman {

/// Wall-clock parts of the last reconstruction (ms) and how the frame solve went.
struct ReconstructTimings {
  double connection_ms = 0;   ///< target triangles and connection maps Q_e
  double frames_ms = 0;       ///< tree propagation and preconditioned CG for the frames
  double orthonormal_ms = 0;  ///< nearest rotation of each frame
  double poisson_ms = 0;      ///< edge vectors and the position solve
  double total_ms = 0;
  int frame_iterations = 0;       ///< CG iterations of the frame solve
  double frame_residual = 0;      ///< final max-abs gradient of the frame energy
};

struct ReconstructorOptions {
  int maxFrameIterations = 300;     ///< CG iteration cap for inconsistent input
  double frameTolerance = 1e-11;    ///< stop when the frame-energy gradient's max-abs is below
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

  /// rl, ra  #E RL / RA vectors against the rest shape (Eq. 1), finite
  /// Returns #V by 3 positions: the least-squares mesh, exact (up to rounding) when some mesh
  /// realises rl, ra. Target lengths are floored at 1e-6 of the rest length and impossible
  /// triangles flattened, so any finite input gives a finite mesh. Throws Error on a wrong
  /// length or a non-finite entry.
  Points reconstruct(const Eigen::VectorXd& rl, const Eigen::VectorXd& ra);
  Points reconstruct(const Rla& x) { return reconstruct(x.rl, x.ra); }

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
/// Returns max_i |R a_i + t - b_i|: the distance of two meshes "up to a rigid motion".
double rigidAlignedMaxError(const Points& a, const Points& b);

}  // namespace panoman
