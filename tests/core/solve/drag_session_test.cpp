// The interactive drag session (core/solve/drag_session.h): L-BFGS on the shell energy with a
// matrix factorised once per handle set.
#include "core/solve/drag_session.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>

#include "core/base/error.h"
#include "core/geometry/mesh_measure.h"
#include "core/geometry/rla.h"
#include "core/io/template_mesh.h"
#include "core/rig/skeleton.h"
#include "core/solve/shell_solver.h"
#include "tests/support/files.h"
#include "tests/support/sanitizer.h"
#include "tests/support/test_meshes.h"

namespace panoman {
namespace {

// Time budgets buy work: the sanitizer build (scripts/sanitize.sh; ASan + UBSan, -O2) evaluates
// the energy about 10x slower, so it gets 10x the budgets for the same work per update.
constexpr double kSlowdown = testsan::kAddressSanitizer ? 10 : 1;
constexpr double kBudgetMs = 20 * kSlowdown;  // per update; tests assert no timing
constexpr double kFrameMs = 30 * kSlowdown;   // an editor frame's budget

/// A limb whose guidance is bent at its middle and twisted; pinned at its left end (x < 0, which
/// bendAndTwist leaves in place), the handle at its right tip.
struct Limb {
  TriMesh mesh = testmesh::limb(3);
  Topology topo{mesh.F, static_cast<int>(mesh.V.rows())};
  Points guidance = testmesh::bendAndTwist(mesh.V, 0.9, 0.7);
  Rla targets = computeRla(topo, mesh.V, guidance);
  std::vector<int> pins;
  int tip = 0;
  Limb() {
    std::vector<int> order(static_cast<std::size_t>(mesh.V.rows()));
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(),
              [&](int a, int b) { return mesh.V(a, 0) < mesh.V(b, 0); });
    pins.assign(order.begin(), order.begin() + 20);
    tip = order.back();
  }
  double size() const { return (mesh.V.colwise().maxCoeff() - mesh.V.colwise().minCoeff()).norm(); }
  /// A session on the guidance starting from `start`.
  DragSession session(const Points& start) const {
    return DragSession(topo, mesh.V, targets.rl, targets.ra, start);
  }
};

double maxDistance(const Points& a, const Points& b) { return (a - b).rowwise().norm().maxCoeff(); }

/// Updates until the session says it has converged (or `calls` updates), at least once.
void runToConvergence(DragSession& s, int calls = 2000) {
  for (int i = 0; i < calls; ++i)
    if (s.update(kBudgetMs), s.lastStats().converged) break;
  EXPECT_TRUE(s.lastStats().converged);
}

/// ShellSolver run to convergence on the session's own energy (small damping) from `V`.
Points solveWithShellSolver(const DragSession& s, Points V) {
  ShellSolver solver(s.shellEnergy());
  ShellSolveOptions o;
  o.maxIterations = 200;
  o.damping = 1e-12;
  o.relativeTolerance = 1e-14;
  solver.solve(V, o);
  return V;
}

TEST(DragSession, EnergyNeverIncreasesWithTheHandleStill) {
  const Limb limb;
  DragSession s = limb.session(limb.guidance);
  const Eigen::Vector3d far = limb.guidance.row(limb.tip).transpose() + Eigen::Vector3d(0, 2, 1);
  s.setHandles(limb.pins, {{limb.tip, far}});
  double last = s.energy().total();
  const double first = last;
  for (int i = 0; i < 30; ++i) {
    s.update(kBudgetMs);
    const double now = s.energy().total();
    EXPECT_LE(now, last) << "update " << i;
    EXPECT_NEAR(s.lastStats().energy.total(), now, 1e-9 * first) << "update " << i;
    last = now;
  }
  EXPECT_LT(last, 0.5 * first);
}

TEST(DragSession, BudgetBelowOneIterationStillMakesProgress) {
  // No step fits in 1 microsecond; the cost estimates decay over calls until one is tried.
  const Limb limb;
  DragSession s = limb.session(limb.mesh.V);
  s.setHandles(limb.pins, {{limb.tip, limb.guidance.row(limb.tip).transpose()}});
  const double first = s.energy().total();
  int steps = 0;
  for (int i = 0; i < 300; ++i) steps += (s.update(1e-3), s.lastStats().iterations);
  EXPECT_GT(steps, 0);
  EXPECT_LT(s.energy().total(), first);
}

TEST(DragSession, ReachableHandleReachesItsTargetAndPinsStayPut) {
  // The guidance itself has zero energy and meets the pins and the handle: from the straight
  // limb the session must bend it into the guidance.
  const Limb limb;
  DragSession s = limb.session(limb.mesh.V);
  const Eigen::Vector3d target = limb.guidance.row(limb.tip).transpose();
  s.setHandles(limb.pins, {{limb.tip, target}});
  runToConvergence(s);
  const double tol = 1e-5 * limb.size();
  EXPECT_LT((s.mesh().row(limb.tip).transpose() - target).norm(), tol);
  for (int p : limb.pins)
    EXPECT_LT((s.mesh().row(p) - limb.mesh.V.row(p)).norm(), tol) << "pinned vertex " << p;
  EXPECT_LT(maxDistance(s.mesh(), limb.guidance), 10 * tol);
}

TEST(DragSession, ConvergesToShellSolversSolution) {
  const Limb limb;
  const Points start = testmesh::smoothNoise(limb.guidance, 0.05, 3);
  DragSession s = limb.session(start);
  const Eigen::Vector3d tipAt = limb.guidance.row(limb.tip).transpose();
  s.setHandles(limb.pins, {{limb.tip, tipAt + Eigen::Vector3d(0, 0.5, 0)}});
  s.update(kBudgetMs);
  s.moveHandle(0, tipAt + Eigen::Vector3d(0.3, 0.8, -0.4));  // E and g are updated in place
  runToConvergence(s);
  const Points reference = solveWithShellSolver(s, start);
  const double converged = s.shellEnergy().energy(reference).total();
  EXPECT_GT(converged, 0);  // the handle is not where the guidance has the tip
  EXPECT_NEAR(s.energy().total(), converged, 1e-6 * converged);
  EXPECT_LT(maxDistance(s.mesh(), reference), 1e-3 * limb.size());
}

TEST(DragSession, NewGuidanceKeepsTheHandles) {
  const Limb limb;
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(limb.topo.numEdges());
  DragSession s(limb.topo, limb.mesh.V, zero, zero, limb.mesh.V);  // the straight limb
  s.setHandles(limb.pins, {{limb.tip, limb.mesh.V.row(limb.tip).transpose()}});
  EXPECT_LT(s.energy().total(), 1e-20);  // meets everything
  s.setTargets(limb.mesh.V, limb.targets.rl, limb.targets.ra);
  EXPECT_EQ(s.pinned(), limb.pins);
  ASSERT_EQ(s.moving().size(), 1u);
  EXPECT_GT(s.energy().total(), 1e-3);
  runToConvergence(s);
  const Points reference = solveWithShellSolver(s, limb.mesh.V);
  const double converged = s.shellEnergy().energy(reference).total();
  EXPECT_NEAR(s.energy().total(), converged, 1e-6 * converged);
}

TEST(DragSession, RefineNeverRaisesTheEnergy) {
  const Limb limb;
  DragSession s = limb.session(limb.guidance);
  s.setHandles(limb.pins, {{limb.tip, limb.guidance.row(limb.tip).transpose() +
                                          Eigen::Vector3d(0.2, 0.6, 0)}});
  s.update(kBudgetMs);
  const double before = s.energy().total();
  s.refine();
  EXPECT_LE(s.energy().total(), before);
  EXPECT_GT(s.lastStats().iterations, 0);
  EXPECT_NEAR(s.lastStats().energy.total(), s.energy().total(), 1e-12 * before);
}

TEST(InvertedTriangles, FoldsCountTurnedLimbsDoNot) {
  const Limb limb;
  ShellEnergy energy(limb.topo, limb.mesh.V);
  EXPECT_TRUE(invertedTriangles(energy, limb.mesh.V).empty());
  // A rigid motion, and the limb bent by 150 degrees and twisted (its ends turned far apart,
  // so no one rigid alignment keeps every normal within 90 degrees of the rest): no hinge folds.
  std::mt19937 rng(3);
  EXPECT_TRUE(invertedTriangles(
                  energy, testmesh::transformed(limb.mesh.V, testmesh::randomRigidMotion(rng)))
                  .empty());
  EXPECT_TRUE(
      invertedTriangles(energy, testmesh::bendAndTwist(limb.mesh.V, 2.6, 1.5, 3.0)).empty());
  // The tip pushed through to the other side of the limb folds the triangles around it.
  Points V = limb.mesh.V;
  V(limb.tip, 0) = 0.5 * V(limb.tip, 0);
  const std::vector<int> bad = invertedTriangles(energy, V);
  EXPECT_FALSE(bad.empty());
  for (int f : bad) {
    const auto row = limb.mesh.F.row(f);
    const bool touchesTip = (row.array() == limb.tip).any();
    bool nextToTip = touchesTip;
    for (int k = 0; k < 3 && !nextToTip; ++k) {
      const int g = limb.topo.faceNeighbors()(f, k);
      nextToTip = g >= 0 && (limb.mesh.F.row(g).array() == limb.tip).any();
    }
    EXPECT_TRUE(nextToTip) << "face " << f;
  }
  // A collapsed triangle counts too.
  V = limb.mesh.V;
  V.row(limb.mesh.F(0, 1)) = V.row(limb.mesh.F(0, 0));
  const std::vector<int> collapsed = invertedTriangles(energy, V);
  EXPECT_NE(std::find(collapsed.begin(), collapsed.end(), 0), collapsed.end());
}

TEST(DragSession, HandlePulledIntoTheLimbFoldsNothing) {
  // The tip pulled into the limb, to its centre: a dent that folds if nothing stops it.
  const Limb limb;
  DragSession s = limb.session(limb.mesh.V);
  const Eigen::Vector3d target = Eigen::Vector3d::Zero();
  s.setHandles(limb.pins, {{limb.tip, target}});
  const double first = s.energy().total();
  for (int i = 0; i < 50; ++i) {
    s.update(kBudgetMs);
    ASSERT_TRUE(s.mesh().allFinite());
    ASSERT_TRUE(invertedTriangles(s.shellEnergy(), s.mesh()).empty()) << "update " << i;
  }
  EXPECT_LT(s.energy().total(), first);
  s.refine();
  EXPECT_TRUE(s.mesh().allFinite());
  EXPECT_TRUE(invertedTriangles(s.shellEnergy(), s.mesh()).empty());
}

/// The template with its own shape as guidance, ~20 pins on the body (the vertices nearest to
/// joints away from the left arm) and the left hand (nearest to the middle knuckle).
struct TemplateDrag {
  TriMesh mesh = loadTemplate();
  Topology topo{mesh.F, static_cast<int>(mesh.V.rows())};
  std::vector<int> pins;
  int hand = 0, wrist = 0;
  TemplateDrag() {
    const Skeleton sk = readSkeleton(std::string(PANOMAN_ASSETS_DIR) + "/skeleton.json",
                                     static_cast<int>(mesh.V.rows()));
    const Points J = regressJoints(sk, mesh.V);
    auto nearest = [&](const char* name) {
      Eigen::Index i = 0;
      (mesh.V.rowwise() - J.row(sk.index(name))).rowwise().squaredNorm().minCoeff(&i);
      return static_cast<int>(i);
    };
    for (const char* n :
         {"pelvis",     "spine1",     "spine2",     "spine3",  "neck",    "head",  "jaw",
          "clavicle_l", "clavicle_r", "shoulder_r", "elbow_r", "wrist_r", "hip_l", "hip_r",
          "knee_l",     "knee_r",     "ankle_l",    "ankle_r", "toes_l",  "toes_r"})
      pins.push_back(nearest(n));
    hand = nearest("middle1_l");
    wrist = nearest("wrist_l");
  }
  DragSession session() const {
    const Eigen::VectorXd zero = Eigen::VectorXd::Zero(topo.numEdges());
    return DragSession(topo, mesh.V, zero, zero, mesh.V);
  }
  /// Finite, nothing inverted (by the session's definition, and by mesh_measure's: a triangle
  /// at odds with its neighbours' normals).
  void expectSound(const DragSession& s) const {
    EXPECT_TRUE(s.mesh().allFinite());
    EXPECT_TRUE(invertedTriangles(s.shellEnergy(), s.mesh()).empty());
    EXPECT_EQ(invertedTriangleFraction(topo, mesh.V, s.mesh()), 0.0);
  }

  /// Two handles pulling the hand and the wrist 1 m apart (contradictory: no mesh meets both).
  void pullHandApart(DragSession& s) const {
    const Eigen::Vector3d away(0, 0, 1.0);
    s.setHandles(pins, {{hand, mesh.V.row(hand).transpose() + away},
                        {wrist, mesh.V.row(wrist).transpose() - away}});
  }
};

TEST(DragSession, HandPulledTwoMetresFromTheBody) {
  const TemplateDrag t;
  DragSession s = t.session();
  const Eigen::Vector3d target = t.mesh.V.row(t.hand).transpose() + Eigen::Vector3d(2.0, 0.5, 0);
  s.setHandles(t.pins, {{t.hand, target}});
  const double first = s.energy().total();
  for (int i = 0; i < 10; ++i) s.update(kFrameMs);
  t.expectSound(s);
  EXPECT_LT(s.energy().total(), first);
  // The hand went towards the target.
  EXPECT_LT((s.mesh().row(t.hand).transpose() - target).norm(),
            (t.mesh.V.row(t.hand).transpose() - target).norm());
}

TEST(DragSession, TwoHandlesPullingOneHandApart) {
  const TemplateDrag t;
  DragSession s = t.session();
  t.pullHandApart(s);
  const double first = s.energy().total();
  for (int i = 0; i < 10; ++i) s.update(kFrameMs);
  t.expectSound(s);
  EXPECT_LT(s.energy().total(), first);
}

TEST(DragSession, OneTrialPerCallStillBacktracksToAStep) {
  // With a 1 us budget each call that tries anything evaluates one trial step. Pulled 1 m apart,
  // the full step fails the line search; the next call must go on with half of it, not start
  // again from the full step (the sanitizer build, ~10x slower, never moved here in 10 calls of
  // 30 ms).
  const TemplateDrag t;
  DragSession s = t.session();
  t.pullHandApart(s);
  const double first = s.energy().total();
  int steps = 0;
  for (int i = 0; i < 600 && steps == 0; ++i) steps += (s.update(1e-3), s.lastStats().iterations);
  EXPECT_GT(steps, 0);
  EXPECT_LT(s.energy().total(), first);
  t.expectSound(s);
}

TEST(DragSession, RejectsBadInput) {
  const Limb limb;
  DragSession s = limb.session(limb.guidance);
  const int nv = static_cast<int>(limb.mesh.V.rows());
  const Eigen::Vector3d ok = Eigen::Vector3d::Zero();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  s.setHandles({1, 2}, {{5, ok}});
  testfiles::expectError(
      [&] {
        s.setHandles({1, nv}, {{5, ok}});
      },
      {"pinned entry 1", "vertex " + std::to_string(nv), "out of range"});
  testfiles::expectError(
      [&] {
        s.setHandles({1}, {{-1, ok}});
      },
      {"moving handle 0", "vertex -1", "out of range"});
  testfiles::expectError(
      [&] {
        s.setHandles({1}, {{5, ok}, {6, Eigen::Vector3d(0, nan, 0)}});
      },
      {"moving handle 1", "vertex 6", "not finite"});
  testfiles::expectError(
      [&] {
        s.setHandles({1}, {{5, Eigen::Vector3d(inf, 0, 0)}});
      },
      {"moving handle 0", "not finite"});
  testfiles::expectError(
      [&] {
        s.setHandles({1, 7}, {{7, ok}});
      },
      {"moving handle 0", "vertex 7", "pinned entry 1"});
  testfiles::expectError(
      [&] {
        s.setHandles({}, {{7, ok}, {7, ok}});
      },
      {"moving handle 1", "vertex 7", "moving handle 0"});
  testfiles::expectError([&] { s.setHandles({3, 3}, {}); }, {"pinned entry 1", "vertex 3"});
  // A rejected set leaves the session as it was.
  EXPECT_EQ(s.pinned(), (std::vector<int>{1, 2}));
  ASSERT_EQ(s.moving().size(), 1u);
  EXPECT_EQ(s.moving()[0].vertex, 5);
  testfiles::expectError([&] { s.moveHandle(1, ok); }, {"moving handle 1", "does not exist"});
  testfiles::expectError([&] { s.moveHandle(-1, ok); }, {"moving handle -1", "does not exist"});
  testfiles::expectError([&] { s.moveHandle(0, Eigen::Vector3d(0, 0, nan)); },
                         {"moving handle 0", "vertex 5", "not finite"});
  testfiles::expectError([&] { s.update(0); }, {"budget"});
  testfiles::expectError([&] { s.update(nan); }, {"budget"});
  // Construction and new guidance: sizes and finiteness.
  Points bad = limb.mesh.V;
  bad(4, 2) = inf;
  testfiles::expectError(
      [&] { DragSession(limb.topo, limb.mesh.V, limb.targets.rl, limb.targets.ra, bad); },
      {"start mesh", "finite"});
  testfiles::expectError(
      [&] { DragSession(limb.topo, bad, limb.targets.rl, limb.targets.ra, limb.mesh.V); },
      {"rest shape", "finite"});
  Eigen::VectorXd rl = limb.targets.rl;
  rl[2] = nan;
  testfiles::expectError([&] { s.setTargets(limb.mesh.V, rl, limb.targets.ra); }, {"RL", "finite"});
  testfiles::expectError(
      [&] { s.setTargets(limb.mesh.V, limb.targets.rl, limb.targets.ra.head(3)); },
      {"RA", std::to_string(limb.topo.numEdges())});
  DragOptions o;
  o.lambda = -1;
  testfiles::expectError(
      [&] {
        DragSession(limb.topo, limb.mesh.V, limb.targets.rl, limb.targets.ra, limb.mesh.V, o);
      },
      {"lambda"});
}

}  // namespace
}  // namespace panoman
