#include "app/bench_arap.h"

#include <chrono>

#ifdef PANOMAN_HAVE_CGAL
#include <CGAL/Simple_cartesian.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/Surface_mesh_deformation.h>
#endif

namespace panoman::app {

#ifdef PANOMAN_HAVE_CGAL

ArapRun runArapCgal(const Points& V, const Triangles& F, const std::vector<int>& pins, int handle,
                    const std::vector<Eigen::Vector3d>& path, int stillIterations) {
  using Kernel = CGAL::Simple_cartesian<double>;
  using Mesh = CGAL::Surface_mesh<Kernel::Point_3>;
  using Vertex = Mesh::Vertex_index;
  using Clock = std::chrono::steady_clock;
  auto ms = [](Clock::time_point t) {
    return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
  };
  Mesh mesh;
  std::vector<Vertex> vertex;
  vertex.reserve(static_cast<std::size_t>(V.rows()));
  for (Eigen::Index i = 0; i < V.rows(); ++i)
    vertex.push_back(mesh.add_vertex(Kernel::Point_3(V(i, 0), V(i, 1), V(i, 2))));
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    mesh.add_face(vertex[static_cast<std::size_t>(F(f, 0))],
                  vertex[static_cast<std::size_t>(F(f, 1))],
                  vertex[static_cast<std::size_t>(F(f, 2))]);
  ArapRun run;
  CGAL::Surface_mesh_deformation<Mesh> deform(mesh);
  deform.insert_roi_vertices(mesh.vertices().begin(), mesh.vertices().end());
  for (int p : pins) deform.insert_control_vertex(vertex[static_cast<std::size_t>(p)]);
  const Vertex h = vertex[static_cast<std::size_t>(handle)];
  deform.insert_control_vertex(h);
  auto t = Clock::now();
  if (!deform.preprocess()) {
    run.note = "CGAL could not factorise the ARAP system";
    return run;
  }
  run.preprocess_ms = ms(t);
  for (const Eigen::Vector3d& target : path) {
    t = Clock::now();
    deform.set_target_position(h, Kernel::Point_3(target.x(), target.y(), target.z()));
    deform.deform(1, 0.0);
    run.frame_ms.push_back(ms(t));
  }
  deform.deform(static_cast<unsigned>(stillIterations), 0.0);
  run.V.resize(V.rows(), 3);
  for (Eigen::Index i = 0; i < V.rows(); ++i) {
    const Kernel::Point_3& p = mesh.point(vertex[static_cast<std::size_t>(i)]);
    run.V.row(i) << p.x(), p.y(), p.z();
  }
  run.available = true;
  return run;
}

#else

ArapRun runArapCgal(const Points&, const Triangles&, const std::vector<int>&, int,
                    const std::vector<Eigen::Vector3d>&, int) {
  ArapRun run;
  run.note =
      "built without CGAL: install Debian's libcgal-dev (scripts/install-deps.sh) and "
      "reconfigure";
  return run;
}

#endif

}  // namespace panoman::app
