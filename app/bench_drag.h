#pragma once
// The drag benchmark of `panoman bench`: core/solve/drag_session.h on the built-in model, with
// CGAL's ARAP (app/bench_arap.h) on the same mesh and handles as a peer.

#include <nlohmann/json_fwd.hpp>
#include <string>

namespace panoman::app {

/// On the model's guidance pose for alpha = (0.8, -0.5, 0.3) and the neutral beta: 20 pins (the
/// vertices nearest to the joints of the trunk, head, right arm and legs) and the left hand
/// (nearest to middle1_l) dragged 20 cm up, out and forward in kDragFrames frames of one
/// update(kDragBudgetMs) each, then held still for 10 updates. Returns
///   drag_step_ms            median wall-clock time of the drag's updates
///   drag_max_step_ms        the slowest of them
///   drag_budget_ms          the budget each update was given
///   drag_iterations_per_update   median L-BFGS iterations per update
///   drag_setup_ms           setHandles (M's numeric factorisation and one evaluation)
///   drag_energy_ratio_10    E after the 10 still updates / E of ShellSolver run to convergence
///                           (damping 1e-9) from the state the still updates began at
///   drag_energy_10, drag_converged_energy, drag_converged_iterations, drag_converged_ms
///   drag_handle_error_mm    the hand's distance to its target after the 10 still updates
///   drag_pin_max_error_mm   the largest distance of a pin from where it was pinned
///   drag_refine_ms, drag_refine_iterations, drag_refine_energy_ratio   refine() after the still
///                           updates (its first call also makes ShellSolver's symbolic analysis)
///   shell_solvers           the convergence of drag_converged_* from the held mesh, three times
///                           alternately by a fresh own solver, the warm one (analysis and
///                           damping kept) and by Ceres (solveShellCeres): {own_ms, own_warm_ms,
///                           ceres_ms (medians), their _range, own/ceres_energy_ratio
///                           (final energy / drag_converged_energy, min and max), iterations,
///                           step_own_warm_ms, step_ceres_ms (one step, as the fit's last stage
///                           takes), step_ceres_over_own_energy}
///   arap_cgal_preprocess_ms, arap_cgal_iteration_ms (median of one iteration per frame on the
///   same path), arap_cgal_shell_energy_ratio (the shell energy of ARAP's mesh after the path
///   and 10 still iterations / the converged one)
/// {"drag_step_ms": null, "drag_note"} when the model file does not exist.
nlohmann::json benchDrag(const std::string& modelPath);

}  // namespace panoman::app
