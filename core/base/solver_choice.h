#pragma once
// Which implementation solves a small nonlinear least-squares problem: the project's own
// (hand-written Levenberg-Marquardt, IRLS, CHOLMOD Gauss-Newton) or Ceres Solver. Both stay
// available so that `panoman bench` and `panoman eval --fit --solver` can compare them in one
// run (docs/measurements.md, "Ceres against the own solvers").

#include <string>

#include "core/base/error.h"

namespace panoman {

enum class Solver { Own, Ceres };

inline const char* solverName(Solver s) { return s == Solver::Ceres ? "ceres" : "own"; }

/// "own" or "ceres"; throws Error naming `where` otherwise.
inline Solver parseSolver(const std::string& name, const std::string& where) {
  if (name == "own") return Solver::Own;
  if (name == "ceres") return Solver::Ceres;
  throw Error(where + ": unknown solver '" + name + "' (own or ceres)");
}

}  // namespace panoman
