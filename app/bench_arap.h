#pragma once
// CGAL's as-rigid-as-possible deformation (Surface_mesh_deformation, spokes and rims) as a peer of
// core/solve/drag_session.h in `panoman bench`. CGAL compiles slowly, so it lives in this one
// translation unit (app/bench_arap.cpp); without CGAL (Debian's libcgal-dev) it reports why.

#include <Eigen/Core>
#include <string>
#include <vector>

#include "core/geometry/mesh.h"

namespace panoman::app {

struct ArapRun {
  bool available = false;
  std::string note;              ///< why it did not run, when it did not
  double preprocess_ms = 0;      ///< region of interest, Laplacian and its factorisation
  std::vector<double> frame_ms;  ///< one deform iteration per frame of `path`
  Points V;                      ///< the mesh after the path and `stillIterations` more iterations
};

/// ARAP on the mesh (V, F) as its own rest: every vertex in the region of interest, `pins` held
/// where they are, `handle` moved along `path` (m) with one iteration per position, then
/// `stillIterations` iterations at the last one.
ArapRun runArapCgal(const Points& V, const Triangles& F, const std::vector<int>& pins, int handle,
                    const std::vector<Eigen::Vector3d>& path, int stillIterations);

}  // namespace panoman::app
