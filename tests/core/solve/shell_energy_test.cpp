// The discrete-shell energy (paper Eq. 6-8, 11) and its Gauss-Newton solver.
#include "core/solve/shell_energy.h"

#include <gtest/gtest.h>

#include <random>

#include "core/base/error.h"
#include "core/geometry/rla.h"
#include "core/solve/shell_solver.h"
#include "tests/support/files.h"
#include "tests/support/test_meshes.h"

namespace panoman {
namespace {

struct Fixture {
  TriMesh mesh = testmesh::limb(2);
  Topology topo{mesh.F, static_cast<int>(mesh.V.rows())};
  Points pose = testmesh::bendAndTwist(mesh.V, 0.9, 0.7);
};

TEST(ShellEnergy, ZeroAtTheTargetPoseAndAtRest) {
  Fixture f;
  ShellEnergy energy(f.topo, f.mesh.V);
  EXPECT_LT(energy.energy(f.mesh.V).total(), 1e-24);
  const Rla x = computeRla(f.topo, f.mesh.V, f.pose);
  energy.setTargets(x.rl, x.ra);
  EXPECT_LT(energy.energy(f.pose).total(), 1e-20);
  EXPECT_GT(energy.energy(f.mesh.V).total(), 1e-3);  // the rest is not the target any more
  // A constraint met by the pose adds nothing; one it misses adds lambda w |d|^2.
  energy.setConstraints({{{{5, 1.0}}, f.pose.row(5).transpose(), 2.0, "v5"}}, 10.0);
  EXPECT_LT(energy.energy(f.pose).total(), 1e-20);
  energy.setConstraintTarget(0, f.pose.row(5).transpose() + Eigen::Vector3d(0, 0.1, 0));
  EXPECT_NEAR(energy.energy(f.pose).constraint, 10.0 * 2.0 * 0.01, 1e-12);
}

TEST(ShellEnergy, JacobianMatchesFiniteDifferences) {
  Fixture f;
  ShellEnergy energy(f.topo, f.mesh.V);
  const Rla x = computeRla(f.topo, f.mesh.V, f.pose);
  energy.setTargets(x.rl, x.ra);
  // A joint-like constraint over three vertices and a vertex handle.
  energy.setConstraints({{{{3, 0.2}, {9, 0.5}, {20, 0.3}}, Eigen::Vector3d(0.1, 0.2, 0.3), 1.5, "j"},
                         {{{7, 1.0}}, Eigen::Vector3d(1, 0, 0), 1.0, "v7"}},
                        4.0);
  const Points V = testmesh::smoothNoise(f.pose, 0.05, 3);
  const auto J = energy.jacobian(V);
  std::mt19937 rng(11);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int trial = 0; trial < 3; ++trial) {
    Points d(V.rows(), 3);
    for (Eigen::Index i = 0; i < d.size(); ++i) d.data()[i] = n(rng);
    const double h = 1e-6;
    const Eigen::VectorXd fd = (energy.residuals(V + h * d) - energy.residuals(V - h * d)) / (2 * h);
    Eigen::VectorXd dx(d.size());
    for (Eigen::Index i = 0; i < V.rows(); ++i) dx.segment<3>(3 * i) = d.row(i).transpose();
    const Eigen::VectorXd an = J * dx;
    EXPECT_LT((an - fd).norm(), 1e-6 * std::max(1.0, fd.norm())) << "trial " << trial;
  }
}

TEST(ShellEnergy, NormalEquationsAreJtJAndJtr) {
  Fixture f;
  ShellEnergy energy(f.topo, f.mesh.V);
  const Rla x = computeRla(f.topo, f.mesh.V, f.pose);
  energy.setTargets(x.rl, x.ra);
  energy.setConstraints({{{{3, 0.25}, {40, 0.75}}, Eigen::Vector3d(0.3, 0.1, 0), 1.0, "j"}}, 3.0);
  const Points V = testmesh::smoothNoise(f.pose, 0.03, 5);
  Eigen::SparseMatrix<double> H;
  Eigen::VectorXd g;
  const ShellEnergyParts parts = energy.normalEquations(V, H, g);
  const Eigen::SparseMatrix<double> J = energy.jacobian(V);
  const Eigen::VectorXd r = energy.residuals(V);
  const Eigen::SparseMatrix<double> JtJ = J.transpose() * J;
  EXPECT_LT((Eigen::MatrixXd(H) - Eigen::MatrixXd(JtJ)).cwiseAbs().maxCoeff(),
            1e-9 * Eigen::MatrixXd(JtJ).cwiseAbs().maxCoeff());
  EXPECT_LT((g - J.transpose() * r).norm(), 1e-9 * std::max(1.0, g.norm()));
  EXPECT_NEAR(parts.total(), r.squaredNorm(), 1e-9 * r.squaredNorm());
  // The pattern only changes when the constraint vertices do.
  const int version = energy.patternVersion();
  energy.setConstraints({{{{40, 0.5}, {3, 0.5}}, Eigen::Vector3d::Zero(), 1.0, "j"}}, 3.0);
  EXPECT_EQ(energy.patternVersion(), version);
  energy.setConstraints({{{{41, 1.0}}, Eigen::Vector3d::Zero(), 1.0, "v"}}, 3.0);
  EXPECT_GT(energy.patternVersion(), version);
}

TEST(ShellEnergy, MatrixFreeGradientIsJtr) {
  Fixture f;
  ShellEnergy energy(f.topo, f.mesh.V);
  const Rla x = computeRla(f.topo, f.mesh.V, f.pose);
  energy.setTargets(x.rl, x.ra);
  energy.setConstraints({{{{3, 0.25}, {40, 0.75}}, Eigen::Vector3d(0.3, 0.1, 0), 1.0, "j"},
                         {{{7, 1.0}}, Eigen::Vector3d(1, 0, 0), 2.0, "v7"}},
                        3.0);
  const Points V = testmesh::smoothNoise(f.pose, 0.03, 5);
  Eigen::VectorXd g, angleErrors;
  const ShellEnergyParts parts = energy.gradient(V, g, &angleErrors);
  const Eigen::VectorXd r = energy.residuals(V);
  const Eigen::VectorXd jtr = energy.jacobian(V).transpose() * r;
  EXPECT_LT((g - jtr).norm(), 1e-12 * std::max(1.0, jtr.norm()));
  const ShellEnergyParts direct = energy.energy(V);
  EXPECT_NEAR(parts.stretch, direct.stretch, 1e-12 * direct.total());
  EXPECT_NEAR(parts.bend, direct.bend, 1e-12 * direct.total());
  EXPECT_NEAR(parts.constraint, direct.constraint, 1e-12 * direct.total());
  const Eigen::VectorXd a = computeDihedralAngles(f.topo, V);
  for (int e = 0; e < f.topo.numEdges(); ++e)
    EXPECT_NEAR(angleErrors[e], wrapAngle(a[e] - energy.targetAngles()[e]), 1e-12) << "edge " << e;
}

TEST(ShellSolver, RecoversThePoseFromAStartFarAway) {
  Fixture f;
  ShellEnergy energy(f.topo, f.mesh.V);
  const Rla x = computeRla(f.topo, f.mesh.V, f.pose);
  energy.setTargets(x.rl, x.ra);
  // Three handles at the pose's own positions fix the rigid motion.
  std::vector<PointConstraint> c;
  for (int v : {0, 17, 60}) c.push_back({{{v, 1.0}}, f.pose.row(v).transpose(), 1.0, ""});
  energy.setConstraints(c, 100.0);
  const Points start = testmesh::smoothNoise(f.pose, 0.1, 9);
  Points V = start;
  ShellSolver solver(energy);
  ShellSolveOptions o;
  o.maxIterations = 50;
  o.relativeTolerance = 1e-12;
  const ShellSolveReport rep = solver.solve(V, o);
  EXPECT_LT(rep.final.total(), 1e-10 * rep.initial.total());
  EXPECT_LT((V - f.pose).rowwise().norm().maxCoeff(), 1e-5);
  // Ceres on the same problem (the energy's analytic Jacobian as its cost functions') also
  // reaches the pose, through ShellSolver and by itself.
  for (const bool direct : {false, true}) {
    Points W = start;
    ShellSolveOptions withCeres = o;
    withCeres.solver = Solver::Ceres;
    const ShellSolveReport cr = direct ? solveShellCeres(energy, W, withCeres) : solver.solve(W, withCeres);
    EXPECT_LT(cr.final.total(), 1e-10 * cr.initial.total()) << direct;
    EXPECT_NEAR(cr.final.total(), energy.energy(W).total(), 1e-12) << direct;
    EXPECT_LT((W - f.pose).rowwise().norm().maxCoeff(), 1e-5) << direct;
    EXPECT_GT(cr.iterations, 0) << direct;
  }
  // A second call reuses the symbolic analysis.
  solver.solve(V, o);
  EXPECT_EQ(solver.analyses(), 1);
}

TEST(ShellSolver, NeverRaisesTheEnergyAndStaysFiniteOnUnreachableHandles) {
  Fixture f;
  ShellEnergy energy(f.topo, f.mesh.V);
  // Contradictory handles: the same vertex pulled to two places, another pulled 100 units away.
  energy.setConstraints({{{{0, 1.0}}, Eigen::Vector3d(100, 0, 0), 1.0, "far"},
                         {{{1, 1.0}}, Eigen::Vector3d(0, 5, 0), 1.0, "a"},
                         {{{2, 1.0}}, Eigen::Vector3d(0, -5, 0), 1.0, "b"}},
                        10.0);
  Points V = f.mesh.V;
  ShellSolver solver(energy);
  const double before = energy.energy(V).total();
  for (const Solver s : {Solver::Own, Solver::Ceres}) {
    Points W = V;
    ShellSolveOptions o;
    o.solver = s;
    const ShellSolveReport rep = solver.solve(W, o);
    EXPECT_TRUE(W.allFinite()) << solverName(s);
    EXPECT_LE(rep.final.total(), before) << solverName(s);
    EXPECT_NEAR(rep.final.total(), energy.energy(W).total(), 1e-9 * before) << solverName(s);
  }
}

TEST(ShellEnergy, RejectsBadInput) {
  Fixture f;
  ShellEnergy energy(f.topo, f.mesh.V);
  const int nv = static_cast<int>(f.mesh.V.rows());
  testfiles::expectError(
      [&] { energy.setConstraints({{{{nv, 1.0}}, Eigen::Vector3d::Zero(), 1.0, "x"}}, 1.0); },
      {"constraint 0", "out of range"});
  testfiles::expectError(
      [&] {
        energy.setConstraints(
            {{{{1, 1.0}}, Eigen::Vector3d(std::nan(""), 0, 0), 1.0, "nan"}}, 1.0);
      },
      {"nan", "not finite"});
  testfiles::expectError(
      [&] { energy.setConstraints({{{{1, 0.5}, {1, 0.5}}, Eigen::Vector3d::Zero(), 1.0, ""}}, 1.0); },
      {"repeats"});
  testfiles::expectError([&] { energy.setConstraints({}, 0.0); }, {"lambda"});
  Eigen::VectorXd rl = Eigen::VectorXd::Zero(f.topo.numEdges());
  rl[3] = std::numeric_limits<double>::infinity();
  testfiles::expectError([&] { energy.setTargets(rl, Eigen::VectorXd::Zero(f.topo.numEdges())); },
                         {"RL", "not finite"});
}

}  // namespace
}  // namespace panoman
