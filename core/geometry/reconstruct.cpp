#include "core/geometry/reconstruct.h"

#include <Eigen/CholmodSupport>
#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <Eigen/SparseCore>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <exception>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "core/base/error.h"

namespace panoman {
namespace {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Clock = std::chrono::steady_clock;

double msSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

/// Frame of a triangle (a, b, c): columns u along a->b, v = n x u, n the unit normal.
Mat3 triangleFrame(const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 u = (b - a).normalized();
  const Vec3 n = (b - a).cross(c - a).normalized();
  Mat3 R;
  R.col(0) = u;
  R.col(1) = n.cross(u);
  R.col(2) = n;
  return R;
}

/// Nearest rotation to M (polar factor). Newton's iteration X <- (X + X^-T) / 2 converges
/// quadratically for the near-orthogonal matrices the frame solve gives; anything else takes the
/// SVD route, which also repairs reflections.
Mat3 nearestRotation(const Mat3& M) {
  Mat3 X = M;
  const double det = X.determinant();
  if (det > 0.5) {
    for (int it = 0; it < 8; ++it) {
      const Mat3 next = 0.5 * (X + X.inverse().transpose());
      const double change = (next - X).cwiseAbs().maxCoeff();
      X = next;
      if (change < 1e-15) return X;
    }
    if ((X.transpose() * X - Mat3::Identity()).cwiseAbs().maxCoeff() < 1e-12) return X;
  }
  Eigen::JacobiSVD<Mat3> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Mat3 U = svd.matrixU();
  const Mat3 V = svd.matrixV();
  if ((U * V.transpose()).determinant() < 0) U.col(2) = -U.col(2);
  return U * V.transpose();
}

using Frames = std::vector<Mat3, Eigen::aligned_allocator<Mat3>>;

/// A CHOLMOD factorisation whose solves reuse their workspace (cholmod_solve2): g solves with
/// the face-graph Laplacian six or more times per call, and a fresh 0.6 MB result per solve costs
/// page faults that took longer than the solve.
class ReusedCholmod : public Eigen::CholmodSimplicialLDLT<Eigen::SparseMatrix<double>> {
 public:
  ReusedCholmod() = default;
  ReusedCholmod(const ReusedCholmod&) = delete;
  ReusedCholmod& operator=(const ReusedCholmod&) = delete;
  ~ReusedCholmod() {
    for (cholmod_dense** d : {&x_, &y_, &e_})
      if (*d) cholmod_free_dense(d, &cholmod());
  }
  /// x = A^-1 b for b (n by 3, column-major); x is resized only when its shape differs.
  void solveInto(const Eigen::Matrix<double, Eigen::Dynamic, 3>& b,
                 Eigen::Matrix<double, Eigen::Dynamic, 3>& x) {
    cholmod_dense B;
    B.nrow = static_cast<size_t>(b.rows());
    B.ncol = 3;
    B.nzmax = B.d = B.nrow;
    B.nzmax *= 3;
    B.x = const_cast<double*>(b.data());
    B.z = nullptr;
    B.xtype = CHOLMOD_REAL;
    B.dtype = CHOLMOD_DOUBLE;
    if (!cholmod_solve2(CHOLMOD_A, m_cholmodFactor, &B, nullptr, &x_, nullptr, &y_, &e_, &cholmod()))
      throw Error("reconstruction: the CHOLMOD solve failed");
    x = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, 3>>(static_cast<const double*>(x_->x),
                                                                  b.rows(), 3);
  }

 private:
  cholmod_dense *x_ = nullptr, *y_ = nullptr, *e_ = nullptr;
};

/// One helper thread for two-part jobs: the caller runs part 0, the helper part 1 — unless the
/// caller finishes its part before the helper has claimed the other, in which case the caller runs
/// it too (on a loaded machine the helper may not get a core in time; nobody waits for it). g posts
/// a few dozen jobs of 0.2-1 ms per call, so the helper spins for the next one (kSpins pauses, a
/// fraction of a millisecond) before it sleeps. Spinning for 2 ms instead made g slower: the
/// spinning thread takes the core's resources from the caller's serial parts.
class LoopHelper {
  static constexpr int kSpins = 20000;
  static void cpuRelax() {
#if defined(__x86_64__) || defined(__i386__)
    __builtin_ia32_pause();  // lets the other hardware thread of the core run
#endif
  }

 public:
  LoopHelper() : thread_([this] { loop(); }) {}
  ~LoopHelper() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
      posted_.fetch_add(1, std::memory_order_release);
    }
    wake_.notify_one();
    thread_.join();
  }
  LoopHelper(const LoopHelper&) = delete;
  LoopHelper& operator=(const LoopHelper&) = delete;

  /// fn(0) and fn(1), one on each thread when the helper is ready in time; returns when both
  /// are done, rethrowing the first exception either threw.
  void run(const std::function<void(int)>& fn) {
    job_ = &fn;
    unsigned job;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      job = posted_.fetch_add(1, std::memory_order_release) + 1;
    }
    wake_.notify_one();
    std::exception_ptr mine;
    try {
      fn(0);
    } catch (...) {
      mine = std::current_exception();
    }
    unsigned previous = job - 1;
    if (claimed_.compare_exchange_strong(previous, job, std::memory_order_acq_rel)) {
      try {
        fn(1);  // the helper did not get to it
      } catch (...) {
        if (!mine) mine = std::current_exception();
      }
    } else {
      for (int spin = 0; finished_.load(std::memory_order_acquire) != job; ++spin) {
        cpuRelax();
        if (spin > 2000) std::this_thread::yield();
      }
      if (!mine && failure_) mine = failure_;
      failure_ = nullptr;
    }
    job_ = nullptr;
    if (mine) std::rethrow_exception(mine);
  }

 private:
  std::mutex mutex_;
  std::condition_variable wake_;
  // Job numbers: posted_ the last posted, claimed_ the last whose part 1 was claimed (by either
  // thread), finished_ the last the helper finished.
  std::atomic<unsigned> posted_{0}, claimed_{0}, finished_{0};
  const std::function<void(int)>* job_ = nullptr;
  std::exception_ptr failure_;
  bool stop_ = false;
  std::thread thread_;

  void loop() {
    unsigned seen = 0;
    for (;;) {
      bool ready = false;
      for (int spin = 0; spin < kSpins && !ready; ++spin) {
        cpuRelax();
        ready = posted_.load(std::memory_order_acquire) != seen;
      }
      if (!ready) {
        std::unique_lock<std::mutex> lock(mutex_);
        wake_.wait(lock, [&] { return posted_.load(std::memory_order_acquire) != seen; });
      }
      {
        std::lock_guard<std::mutex> lock(mutex_);
        if (stop_) return;
        seen = posted_.load(std::memory_order_acquire);
      }
      unsigned previous = seen - 1;
      if (!claimed_.compare_exchange_strong(previous, seen, std::memory_order_acq_rel))
        continue;  // the caller ran part 1 itself
      try {
        (*job_)(1);
      } catch (...) {
        failure_ = std::current_exception();
      }
      finished_.store(seen, std::memory_order_release);
    }
  }
};

}  // namespace

struct Reconstructor::Impl {
  Topology topo;
  Points rest;
  ReconstructorOptions options;
  Eigen::VectorXd restLength, restAngle;

  // Breadth-first spanning tree of the face graph rooted at face 0, in visiting order.
  std::vector<int> treeOrder, treeParentEdge;
  Mat3 rootFrame;
  int anchorVertex = 0;

  // Scalar face-graph Laplacian without the root face (unknown index f - 1), and the vertex-graph
  // Laplacian weighted by faces per edge without the anchor vertex. Both depend only on topology.
  ReusedCholmod faceSolver, vertexSolver;
  std::vector<int> vertexUnknown;  // vertex -> unknown index, -1 for the anchor

  std::unique_ptr<LoopHelper> helper;  // options.threads == 2
  // faceEdges(f, k) enters f's gradient with +1 when f is edgeFaces(e, 0), -1 otherwise.
  Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor> faceEdgeSign;

  // Scratch reused across calls.
  Eigen::VectorXd length, angle;
  Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor> edgeTorque;  // per edge: c_e
  Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor> localTri;  // per face: |ab|, cx, cy
  Frames Q, R, trial, trial2;
  bool haveWarm = false;  // R holds the previous call's solved frames for this rest shape
  Eigen::Matrix<double, Eigen::Dynamic, 3> grad, trialGrad, precGrad, prevGrad, prevPrec, dir;
  Eigen::Matrix<double, Eigen::Dynamic, 3> solveIn, solveOut;  // right-hand sides and solutions
  ReconstructTimings timings;

  Impl(const Topology& t, const Points& x, const ReconstructorOptions& o, const std::string& what)
      : topo(t), options(o) {
    topo.requireClosedConnected(what);
    anchorVertex = topo.faces()(0, 0);
    buildTree();
    factorLaplacians();
    const int nf = topo.numFaces();
    if (options.threads < 1 || options.threads > 2)
      throw Error("reconstruction: threads must be 1 or 2, not " + std::to_string(options.threads));
    if (options.threads == 2) helper = std::make_unique<LoopHelper>();
    faceEdgeSign.resize(nf, 3);
    for (int f = 0; f < nf; ++f)
      for (int k = 0; k < 3; ++k)
        faceEdgeSign(f, k) = topo.edgeFaces()(topo.faceEdges()(f, k), 0) == f ? 1.0 : -1.0;
    edgeTorque.resize(topo.numEdges(), 3);
    localTri.resize(nf, 3);
    Q.resize(topo.numEdges());
    trial.resize(nf);
    trial2.resize(nf);
    R.resize(nf);
    setRest(x, what);
  }

  /// Everything that depends on the rest shape (and nothing that depends only on topology).
  void setRest(const Points& x, const std::string& what) {
    if (x.rows() != topo.numVertices())
      throw Error(what + ": has " + std::to_string(x.rows()) + " vertices, the topology " +
                  std::to_string(topo.numVertices()));
    if (!x.allFinite()) throw Error(what + ": positions contain NaN or infinity");
    Eigen::VectorXd lengths = computeEdgeLengths(topo, x);
    for (int e = 0; e < topo.numEdges(); ++e)
      if (!(lengths[e] > 0)) throw Error(what + ": edge " + std::to_string(e) + " has zero length");
    rest = x;
    haveWarm = false;
    restLength = std::move(lengths);
    restAngle = computeDihedralAngles(topo, rest);
    const auto& F = topo.faces();
    rootFrame = triangleFrame(rest.row(F(0, 0)), rest.row(F(0, 1)), rest.row(F(0, 2)));
  }

  void buildTree() {
    const int nf = topo.numFaces();
    treeParentEdge.assign(nf, -2);
    treeOrder.clear();
    treeOrder.reserve(nf);
    treeOrder.push_back(0);
    treeParentEdge[0] = -1;
    for (size_t i = 0; i < treeOrder.size(); ++i) {
      const int f = treeOrder[i];
      for (int k = 0; k < 3; ++k) {
        const int g = topo.faceNeighbors()(f, k);
        if (treeParentEdge[g] != -2) continue;
        treeParentEdge[g] = topo.faceEdges()(f, k);
        treeOrder.push_back(g);
      }
    }
  }

  void factorLaplacians() {
    const int nf = topo.numFaces(), nv = topo.numVertices();
    const auto& EF = topo.edgeFaces();
    std::vector<Eigen::Triplet<double>> t;
    t.reserve(4 * static_cast<size_t>(topo.numEdges()));
    auto add = [&t](int i, int j, double w) {
      if (i >= 0 && j >= 0) t.emplace_back(i, j, w);
    };
    for (int e = 0; e < topo.numEdges(); ++e) {
      const int a = EF(e, 0) - 1, b = EF(e, 1) - 1;  // face 0 is fixed
      add(a, a, 1);
      add(b, b, 1);
      add(a, b, -1);
      add(b, a, -1);
    }
    Eigen::SparseMatrix<double> Lf(nf - 1, nf - 1);
    Lf.setFromTriplets(t.begin(), t.end());
    faceSolver.compute(Lf);
    if (faceSolver.info() != Eigen::Success)
      throw Error("face-graph Laplacian: factorisation failed");

    vertexUnknown.assign(nv, -1);
    for (int v = 0, u = 0; v < nv; ++v)
      if (v != anchorVertex) vertexUnknown[v] = u++;
    t.clear();
    const auto& E = topo.edges();
    for (int e = 0; e < topo.numEdges(); ++e) {
      const int a = vertexUnknown[E(e, 0)], b = vertexUnknown[E(e, 1)];
      add(a, a, 2);  // every edge of a closed mesh is seen by two triangles
      add(b, b, 2);
      add(a, b, -2);
      add(b, a, -2);
    }
    Eigen::SparseMatrix<double> Lv(nv - 1, nv - 1);
    Lv.setFromTriplets(t.begin(), t.end());
    vertexSolver.compute(Lv);
    if (vertexSolver.info() != Eigen::Success)
      throw Error("vertex-graph Laplacian: factorisation failed");
  }

  /// body(lo, hi, part) over [0, n) in two parts split at n / 2, on two threads with the helper;
  /// the split is the same with one thread, so sums over parts round alike.
  template <class Body>
  void forRange(int n, const Body& body) {
    const int mid = n / 2;
    if (!helper) {
      body(0, mid, 0);
      body(mid, n, 1);
      return;
    }
    helper->run([&](int part) { part ? body(mid, n, 1) : body(0, mid, 0); });
  }

  void checkInput(const Eigen::VectorXd& v, const char* name) const {
    if (v.size() != topo.numEdges())
      throw Error(std::string(name) + " has " + std::to_string(v.size()) +
                  " entries; the mesh has " + std::to_string(topo.numEdges()) + " edges");
    for (Eigen::Index e = 0; e < v.size(); ++e)
      if (!std::isfinite(v[e]))
        throw Error(std::string(name) + " entry " + std::to_string(e) + " is not finite");
  }

  /// Target triangle shapes in their own frames and the connection maps (Appendix A, Fig. 22).
  void computeConnectionMaps() {
    const auto& F = topo.faces();
    const auto& FE = topo.faceEdges();
    forRange(topo.numFaces(), [&](int lo, int hi, int) {
      for (int f = lo; f < hi; ++f) {
        const double lab = length[FE(f, 0)], lbc = length[FE(f, 1)], lca = length[FE(f, 2)];
        const double cx = (lab * lab + lca * lca - lbc * lbc) / (2.0 * lab);
        // Impossible triangles (noise) are flattened, never degenerate: keep a sliver of height.
        const double floorH = 1e-6 * std::max({lab, lbc, lca});
        const double cy = std::sqrt(std::max(lca * lca - cx * cx, floorH * floorH));
        localTri.row(f) << lab, cx, cy;
      }
    });
    auto corner = [&](int f, int v) -> Vec3 {
      const int k = F(f, 0) == v ? 0 : (F(f, 1) == v ? 1 : 2);
      if (k == 0) return Vec3::Zero();
      if (k == 1) return Vec3(localTri(f, 0), 0, 0);
      return Vec3(localTri(f, 1), localTri(f, 2), 0);
    };
    const auto& E = topo.edges();
    const auto& EF = topo.edgeFaces();
    const Vec3 zAxis = Vec3::UnitZ();
    forRange(topo.numEdges(), [&](int lo, int hi, int) {
      for (int e = lo; e < hi; ++e) {
        const int f0 = EF(e, 0), f1 = EF(e, 1), v0 = E(e, 0), v1 = E(e, 1);
        // Edge direction v0 -> v1 in each face's local frame; the normal of f1 is that of f0
        // turned about the edge by the dihedral angle: n1 = Rot(t, a) n0, which for t0 in the
        // face's plane (t0 . z = 0) is cos(a) z + sin(a) t0 x z (Rodrigues).
        const Vec3 t0 = (corner(f0, v1) - corner(f0, v0)).normalized();
        const Vec3 t1 = (corner(f1, v1) - corner(f1, v0)).normalized();
        const Vec3 n1 = std::cos(angle[e]) * zAxis + std::sin(angle[e]) * t0.cross(zAxis);
        Mat3 A, B;
        A << t0, n1, t0.cross(n1);
        B << t1, zAxis, t1.cross(zAxis);
        Q[e] = A * B.transpose();  // f1's axes in f0's frame: R_f1 = R_f0 Q_e
      }
    });
  }

  /// Frame energy of Appendix A, E = sum_e ||R_f0 Q_e - R_f1||_F^2 (= sum_e ||G_e - I||_F^2 =
  /// sum_e (6 - 2 tr G_e) with G_e = R_f0 Q_e R_f1^T, as R_f1 is a rotation), and its gradient
  /// with respect to left rotations R_t <- exp([w_t]) R_t (#F by 3, row 0 zero: the root frame is
  /// fixed).
  double frameEnergy(const Frames& frames, Eigen::Matrix<double, Eigen::Dynamic, 3>* gradient) {
    const auto& EF = topo.edgeFaces();
    double part[2] = {0, 0};
    forRange(topo.numEdges(), [&](int lo, int hi, int k) {
      double energy = 0;
      for (int e = lo; e < hi; ++e) {
        // M = R_f0 Q_e and the difference to R_f1: one 3 x 3 product, no cancellation.
        const Mat3 M = frames[EF(e, 0)] * Q[e];
        const Mat3& R1 = frames[EF(e, 1)];
        energy += (M - R1).squaredNorm();
        if (!gradient) continue;
        // d E / d w_f0 = 4 c_e and d E / d w_f1 = -4 c_e, c_e = vee(skew(G_e)), from the three
        // off-diagonal pairs of G_e = M R_f1^T: G_e(i, j) = M.row(i) . R_f1.row(j).
        const auto g = [&](int i, int j) { return M.row(i).dot(R1.row(j)); };
        edgeTorque.row(e) << 2.0 * (g(2, 1) - g(1, 2)), 2.0 * (g(0, 2) - g(2, 0)),
            2.0 * (g(1, 0) - g(0, 1));
      }
      part[k] = energy;
    });
    if (gradient) {
      // Each face gathers its three edges' terms (no two threads write one row).
      const auto& FE = topo.faceEdges();
      gradient->resize(topo.numFaces(), 3);
      gradient->row(0).setZero();
      forRange(topo.numFaces(), [&](int lo, int hi, int) {
        for (int f = std::max(lo, 1); f < hi; ++f)
          gradient->row(f) = faceEdgeSign(f, 0) * edgeTorque.row(FE(f, 0)) +
                             faceEdgeSign(f, 1) * edgeTorque.row(FE(f, 1)) +
                             faceEdgeSign(f, 2) * edgeTorque.row(FE(f, 2));
      });
    }
    return part[0] + part[1];
  }

  /// frames_t = exp([tau d_t]) base_t for every face but the root.
  void rotateFrames(const Frames& base, const Eigen::Matrix<double, Eigen::Dynamic, 3>& d,
                    double tau, Frames& out) {
    out[0] = base[0];
    forRange(topo.numFaces(), [&](int lo, int hi, int) {
      for (int t = std::max(lo, 1); t < hi; ++t) {
        const Vec3 w = tau * d.row(t).transpose();
        const double theta = w.norm();
        out[t] = theta > 0
                     ? Mat3(Eigen::AngleAxisd(theta, w / theta).toRotationMatrix() * base[t])
                     : base[t];
      }
    });
  }

  /// Frames of Appendix A: argmin E over rotations with R_0 fixed. Start from frames propagated
  /// along the spanning tree (the exact minimiser when the input is realisable), then nonlinear
  /// conjugate gradients (Polak-Ribiere) preconditioned by 4 * (face-graph Laplacian) (x) I3,
  /// which is exactly the energy's Hessian at a realisable input, with a safeguarded quadratic
  /// line search so the energy never increases.
  void solveFrames() {
    const int nf = topo.numFaces();
    const auto& EF = topo.edgeFaces();
    // The tree start goes to `trial` so that R can still hold the previous frames.
    Frames& tree = trial;
    tree[0] = rootFrame;
    for (size_t i = 1; i < treeOrder.size(); ++i) {
      const int c = treeOrder[i], e = treeParentEdge[c];
      tree[c] =
          EF(e, 1) == c ? Mat3(tree[EF(e, 0)] * Q[e]) : Mat3(tree[EF(e, 1)] * Q[e].transpose());
    }
    timings.warm_start = false;
    double energy = 0;
    if (options.warmStart && haveWarm) {
      energy = frameEnergy(R, &grad);  // the previous call's frames, kept in R if better
      timings.warm_start = energy < frameEnergy(tree, nullptr);
    }
    if (!timings.warm_start) {
      std::swap(R, tree);
      energy = frameEnergy(R, &grad);
    }
    auto precondition = [&](const Eigen::Matrix<double, Eigen::Dynamic, 3>& g,
                            Eigen::Matrix<double, Eigen::Dynamic, 3>& out) {
      out.resize(nf, 3);
      out.row(0).setZero();
      solveIn.resize(nf - 1, 3);
      solveIn = 0.25 * g.bottomRows(nf - 1);
      faceSolver.solveInto(solveIn, solveOut);
      out.bottomRows(nf - 1) = solveOut;
    };
    precondition(grad, precGrad);
    dir = -precGrad;
    int it = 0;
    for (; it < options.maxFrameIterations; ++it) {
      if (grad.cwiseAbs().maxCoeff() <= options.frameTolerance) break;
      double slope = (grad.array() * dir.array()).sum();
      if (!(slope < 0)) {  // not a descent direction: restart along the preconditioned gradient
        dir = -precGrad;
        slope = (grad.array() * dir.array()).sum();
      }
      // E(tau) ~ E + slope tau + C tau^2: try tau = 1, then the minimiser of the fitted parabola.
      // The step tau = 1 is taken most of the time: its gradient comes with its energy, so an
      // accepted step costs one pass over the edges.
      rotateFrames(R, dir, 1.0, trial);
      double tau = 1.0, best = frameEnergy(trial, &trialGrad);
      bool bestHasGradient = true;
      const double C = best - energy - slope;
      const double tauFit = C > 0 ? std::clamp(-slope / (2.0 * C), 0.05, 4.0) : 1.0;
      if (tauFit < 0.7 || tauFit > 1.4) {  // tau = 1 is far from the parabola's minimum
        rotateFrames(R, dir, tauFit, trial2);
        const double fitted = frameEnergy(trial2, nullptr);
        if (fitted < best) {
          best = fitted;
          tau = tauFit;
          bestHasGradient = false;
          std::swap(trial, trial2);
        }
      }
      while (!(best < energy) && tau > 1e-6) {  // backtrack
        tau *= 0.25;
        rotateFrames(R, dir, tau, trial);
        best = frameEnergy(trial, nullptr);
        bestHasGradient = false;
      }
      if (!(best < energy)) break;  // no descent left at rounding level
      std::swap(R, trial);
      prevGrad.swap(grad);
      prevPrec = precGrad;
      if (bestHasGradient) {
        grad.swap(trialGrad);
        energy = best;
      } else {
        energy = frameEnergy(R, &grad);
      }
      precondition(grad, precGrad);
      const double beta = std::max(0.0, (grad.array() * (precGrad - prevPrec).array()).sum() /
                                            (prevGrad.array() * prevPrec.array()).sum());
      dir = -precGrad + beta * dir;
    }
    timings.frame_iterations = it;
    timings.frame_residual = grad.cwiseAbs().maxCoeff();
    haveWarm = options.warmStart;
  }

  /// Rounding drift only: the Gauss-Newton updates are exact rotations.
  void orthonormalise() {
    forRange(topo.numFaces(), [&](int lo, int hi, int) {
      for (int t = std::max(lo, 1); t < hi; ++t) R[t] = nearestRotation(R[t]);
    });
  }

  Points solvePositions() {
    const auto& F = topo.faces();
    const int nv = topo.numVertices();
    Eigen::Matrix<double, Eigen::Dynamic, 3>& rhs = solveIn;
    rhs.resize(nv - 1, 3);
    rhs.setZero();
    const Vec3 anchor = rest.row(anchorVertex).transpose();
    for (int f = 0; f < topo.numFaces(); ++f) {
      const Vec3 A = Vec3::Zero(), B(localTri(f, 0), 0, 0), C(localTri(f, 1), localTri(f, 2), 0);
      const Vec3 corners[3] = {A, B, C};
      for (int k = 0; k < 3; ++k) {
        const int a = F(f, k), b = F(f, (k + 1) % 3);
        // Target edge vector b - a in world coordinates; energy |x_b - x_a - d|^2.
        const Vec3 d = R[f] * (corners[(k + 1) % 3] - corners[k]);
        const int ua = vertexUnknown[a], ub = vertexUnknown[b];
        if (ub >= 0) {
          rhs.row(ub) += d.transpose();
          if (ua < 0) rhs.row(ub) += anchor.transpose();
        }
        if (ua >= 0) {
          rhs.row(ua) -= d.transpose();
          if (ub < 0) rhs.row(ua) += anchor.transpose();
        }
      }
    }
    vertexSolver.solveInto(rhs, solveOut);
    const Eigen::Matrix<double, Eigen::Dynamic, 3>& x = solveOut;
    Points V(nv, 3);
    for (int v = 0; v < nv; ++v) {
      if (vertexUnknown[v] < 0)
        V.row(v) = anchor.transpose();
      else
        V.row(v) = x.row(vertexUnknown[v]);
    }
    return V;
  }

  Points run(const Eigen::VectorXd& rl, const Eigen::VectorXd& ra) {
    checkInput(rl, "RL vector");
    checkInput(ra, "RA vector");
    const auto t0 = Clock::now();
    length = restLength.cwiseProduct((rl.array() + 1.0).max(1e-6).matrix());
    angle = restAngle + ra;
    computeConnectionMaps();
    const auto t1 = Clock::now();
    solveFrames();
    const auto t2 = Clock::now();
    orthonormalise();
    const auto t3 = Clock::now();
    Points V = solvePositions();
    timings.connection_ms = std::chrono::duration<double, std::milli>(t1 - t0).count();
    timings.frames_ms = std::chrono::duration<double, std::milli>(t2 - t1).count();
    timings.orthonormal_ms = std::chrono::duration<double, std::milli>(t3 - t2).count();
    timings.poisson_ms = msSince(t3);
    timings.total_ms = msSince(t0);
    if (!V.allFinite()) {
      haveWarm = false;
      throw Error("reconstruction produced non-finite positions");
    }
    return V;
  }
};

Reconstructor::Reconstructor(const Topology& topo, const Points& rest,
                             const ReconstructorOptions& options, const std::string& what)
    : impl_(std::make_unique<Impl>(topo, rest, options, what)) {}
Reconstructor::~Reconstructor() = default;
Reconstructor::Reconstructor(Reconstructor&&) noexcept = default;
Reconstructor& Reconstructor::operator=(Reconstructor&&) noexcept = default;

void Reconstructor::setRest(const Points& rest, const std::string& what) {
  impl_->setRest(rest, what);
}

Points Reconstructor::reconstruct(const Eigen::VectorXd& rl, const Eigen::VectorXd& ra) {
  return impl_->run(rl, ra);
}
const ReconstructTimings& Reconstructor::lastTimings() const { return impl_->timings; }

void Reconstructor::forRange(int n, const std::function<void(int lo, int hi, int part)>& body) {
  impl_->forRange(n, body);
}
const Topology& Reconstructor::topology() const { return impl_->topo; }
const Points& Reconstructor::rest() const { return impl_->rest; }

Points reconstruct(const Topology& topo, const Points& rest, const Rla& x) {
  Reconstructor g(topo, rest);
  return g.reconstruct(x);
}

Points rigidlyAligned(const Points& a, const Points& b) {
  const Eigen::RowVector3d ca = a.colwise().mean(), cb = b.colwise().mean();
  const Eigen::MatrixX3d A = a.rowwise() - ca, B = b.rowwise() - cb;
  const Mat3 H = A.transpose() * B;
  Eigen::JacobiSVD<Mat3> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Mat3 D = Mat3::Identity();
  if ((svd.matrixV() * svd.matrixU().transpose()).determinant() < 0) D(2, 2) = -1;
  const Mat3 Rm = svd.matrixV() * D * svd.matrixU().transpose();
  return (A * Rm.transpose()).rowwise() + cb;
}

double rigidAlignedMaxError(const Points& a, const Points& b) {
  return (rigidlyAligned(a, b) - b).rowwise().norm().maxCoeff();
}

}  // namespace panoman
