#pragma once
// Interactive posing by vertex handles (paper §5, Eq. 6-8 with the vertex constraints of Eq. 11;
// DESIGN.md §1 "Posing by constraints"): the editor's drag loop.
//
// The energy is core/solve/shell_energy.h's E(V) = E_S + E_B + lambda E_C, with the guidance
// targets (rest shape B_S(alpha), RL, RA) fixed and one point constraint per handle: pinned
// vertices are held where they were when the handles were set, moving handles pull a vertex to a
// target.
//
// The scheme: L-BFGS on E itself (the same function the fit and ShellSolver minimise), whose
// initial inverse Hessian is a constant matrix factorised once per handle set (Liu, Bouaziz &
// Kavan 2017, "Quasi-Newton methods for real-time simulation of hyperelastic materials"):
//   M = sum_e (1 / l_rest_e^2) L_e + sum_e w_e c_e c_e^T + sum_k lambda w_k c_k c_k^T     (#V x #V)
// applied to x, y and z alike (M ⊗ I_3). L_e is the graph Laplacian of edge e (the stretch row's
// J^T J with the edge direction's u u^T replaced by I), c_e the four hinge coefficients of the
// dihedral angle's gradient on the rest shape (grad a_e = c_e ⊗ n for a flat hinge; Bergou et
// al. 2006's quadratic bending), the last sum the constraints' own J^T J. M is J^T J made
// isotropic: it does not depend on the pose, so rotations of a limb do not age it; it depends on
// the rest shape and the handle set only, and a moving target changes E_C by a linear term, so
// the curvature pairs L-BFGS collects stay valid while a handle moves. Each iteration costs one
// matrix-free gradient (ShellEnergy::gradient), one solve with M's factor (CHOLMOD simplicial,
// three right-hand sides) and a line search on E.
//
// Why this scheme, measured on the template (13380 vertices, its own shape as guidance, lambda
// 1e4, 20 pins, the left hand dragged 20 cm in 30 frames, then 10 still updates; the minimum is
// E = 0.778; machine load 3-4, i.e. two other jobs on the 2 cores, so times are relative):
//                                                  ms/update  E after drag  after 10 still
//   L-BFGS on M (16 pairs), 3 iterations per update   26          0.857         0.782
//   Gauss-Newton, CG preconditioned by M ⊗ I_3, 8 it  28          1.08          0.890
//   Gauss-Newton, CG preconditioned by M ⊗ I_3, 4 it  18          1.67          1.41
//   Gauss-Newton, 3 CG iterations preconditioned by J^T J of the start (CHOLMOD supernodal,
//     3 x 13380 unknowns: 220 ms to factorise, 11 ms per solve; a turned limb ages it)
//                                                      54          103           65.7
//   exact Gauss-Newton (ShellSolver), 1 per update    >= 100      0.778         0.778
// Exact Gauss-Newton steps track the drag perfectly but cost a factorisation each (with
// ShellSolver's default damping floor of 1e-4 they stall instead: E = 194 after the drag, a tent
// at the handle). Per L-BFGS iteration: gradient 2.1 ms, solve with M 0.9 ms, two-loop 0.5 ms
// (best of 15 runs at load 4). On the built-in model see `panoman bench --json` (drag_*) and
// README.
//
// Folds. A hinge (interior edge) is folded when its dihedral angle differs from the guidance's
// (the target a*_e = a_rest_e + RA_e) by more than 90 degrees: |wrap(a_e(V) - a*_e)| > pi / 2.
// A triangle is inverted when one of its three hinges is folded, or when its area is zero or not
// finite. This is local and rotation-invariant: a whole arm lifted over the head turns its
// normals by more than 90 degrees against the guidance pose after one rigid alignment of the
// body, but folds no hinge; a triangle pushed through its neighbours, or a patch turned inside
// out, folds the hinges along its border. The line search rejects every step that folds a hinge
// that was not folded, collapses a triangle or gives a non-finite energy, so a session that starts
// without inverted triangles never makes one — whatever the handles ask for (a hand pulled 2 m from
// the body, two handles pulling one hand apart): E then stays finite and only decreases.
#include <Eigen/Core>
#include <memory>
#include <vector>

#include "core/geometry/mesh.h"
#include "core/geometry/topology.h"
#include "core/solve/shell_energy.h"
#include "core/solve/shell_solver.h"

namespace panoman {

/// A moving handle: `vertex` should be at `target` (m).
struct DragHandle {
  int vertex = 0;
  Eigen::Vector3d target = Eigen::Vector3d::Zero();
};

struct DragOptions {
  /// lambda of Eq. 6, in m^-2: a handle 1 mm from its target costs lambda * 1e-6. With 1e4 a
  /// hand dragged 20 cm on the template ends ~1 mm short of its target.
  double lambda = 1e4;
  double pinWeight = 1.0;     ///< w_k of a pinned vertex (> 0)
  double handleWeight = 1.0;  ///< w_k of a moving handle (> 0)
  int history = 16;           ///< L-BFGS curvature pairs kept (>= 1)
  /// update() stops when an iteration lowers E by less than this fraction of it.
  double relativeTolerance = 1e-10;
};

/// Per-call figures of update(), refine() and setHandles().
struct DragStats {
  int iterations = 0;      ///< accepted steps: L-BFGS (update) or Gauss-Newton (refine)
  int evaluations = 0;     ///< energy-and-gradient evaluations (update)
  int factorizations = 0;  ///< numeric factorisations (setHandles: 1; refine: ShellSolver's)
  double ms = 0;           ///< wall-clock time of the call
  bool converged =
      false;  ///< update: stopped by the tolerance (or no descent left), not the budget
  ShellEnergyParts energy;  ///< E at the mesh the call returned
};

/// Triangles of V inverted against the guidance of `energy` (see the header comment: a folded
/// hinge, or zero or non-finite area), sorted.
///   V  #V by 3 positions on energy.topology()
std::vector<int> invertedTriangles(const ShellEnergy& energy, const Points& V);

class DragSession {
 public:
  /// `topo` (closed) must outlive the session. `rest` (#V by 3, m) is B_S(alpha); `rl`, `ra`
  /// (#E each) the guidance RL, RA (ModelEvaluator::lastRl / lastRa for the current sliders);
  /// `start` (#V by 3) the mesh to begin from (usually the guidance pose, ModelEvaluator's
  /// output). No handles: update() then only relaxes the mesh towards the targets. Factorises M
  /// once. Throws Error on wrong sizes, non-finite values or a degenerate rest triangle.
  DragSession(const Topology& topo, const Points& rest, const Eigen::VectorXd& rl,
              const Eigen::VectorXd& ra, const Points& start, const DragOptions& options = {});
  ~DragSession();
  DragSession(DragSession&&) noexcept;
  DragSession& operator=(DragSession&&) noexcept;

  /// New guidance (the sliders moved): rest shape, RL, RA as in the constructor. Keeps the mesh
  /// and the handles; re-factorises M.
  void setTargets(const Points& rest, const Eigen::VectorXd& rl, const Eigen::VectorXd& ra);

  /// Replaces the handles: `pinned` vertices stay where they are in the current mesh, `moving`
  /// handle k pulls its vertex to its target. Re-factorises M (M's symbolic analysis is kept:
  /// single-vertex handles only touch its diagonal). Throws Error — one line naming the entry —
  /// on a vertex out of range, a non-finite target, a vertex both pinned and moving, a vertex
  /// moved by two handles or pinned twice; the session is unchanged then.
  void setHandles(const std::vector<int>& pinned, const std::vector<DragHandle>& moving);
  /// Moves handle k's target (no re-factorisation; the L-BFGS history is kept). Throws Error when
  /// k is not a moving handle or the target is not finite.
  void moveHandle(int k, const Eigen::Vector3d& target);

  /// Improves the mesh, warm-started from the last result, for at most `budget_ms` of wall-clock
  /// time (> 0): no step starts that the measured cost of past ones (with a 10 % margin) says
  /// would end after it — a process descheduled by a busy machine can still overrun by a time
  /// slice. A budget below the cost of one iteration (~4 ms on the template) lets a step run
  /// only every few calls. Never raises E, never folds a hinge. Returns the mesh (valid until the
  /// next call).
  const Points& update(double budget_ms);
  /// Gauss-Newton iterations of ShellSolver on the same energy, from the current mesh (for mouse
  /// release; ~100 ms per iteration on the template). A result that would fold a hinge is
  /// discarded. Clears the L-BFGS history.
  const Points& refine(const ShellSolveOptions& options = refineOptions());
  /// At most five iterations, none started after 1 s, with damping 1e-8: ShellSolver's default
  /// floor of 1e-4 (relative to diag J^T J) is stiffer than the soft articulation modes a drag
  /// moves along and stalls them (a 20 cm hand drag on the template: 30 iterations reach 0.855,
  /// with 1e-9 7 iterations reach the minimum 0.778).
  static ShellSolveOptions refineOptions();

  const Points& mesh() const;
  /// E at the current mesh (ShellEnergy::energy).
  ShellEnergyParts energy() const;
  /// The energy with the session's targets and handles (pins first, then the moving handles).
  const ShellEnergy& shellEnergy() const;
  /// Figures of the last setHandles, update or refine.
  const DragStats& lastStats() const;
  const std::vector<int>& pinned() const;
  const std::vector<DragHandle>& moving() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace panoman
