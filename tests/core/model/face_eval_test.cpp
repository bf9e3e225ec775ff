#include "core/model/face_eval.h"

#include <gtest/gtest.h>

#include <random>

#include "core/geometry/rla.h"
#include "core/geometry/topology.h"
#include "tests/support/synthetic_model.h"
#include "tests/support/test_meshes.h"

namespace panoman {
namespace {

// The projection is least squares: the residual of each kind is orthogonal to every face
// component, the other groups stay at the neutral, and the projector built once gives what the
// one-call projectFace gives.
TEST(FaceProjector, ResidualIsOrthogonalToTheFaceComponents) {
  const TriMesh mesh = testmesh::icosphere(2);
  const PanoManModel m = testmodel::syntheticModel(mesh, {}, 21);
  const Topology topo(m.faces, m.numVertices());
  const FaceProjector projector(m, topo);
  std::mt19937 rng(22);
  std::normal_distribution<double> n(0.0, 0.02);
  for (int trial = 0; trial < 3; ++trial) {
    Points target = m.shapeMean;
    for (Eigen::Index v = 0; v < target.rows(); ++v)
      for (int c = 0; c < 3; ++c) target(v, c) += n(rng);
    const ModelParams p = projector.project(target);
    const Rla r = computeRla(topo, m.shapeMean, target);
    const Eigen::VectorXd* x[kModelKinds] = {&r.rl, &r.ra};
    const ModelParams neutral = neutralParams(m);
    for (int k = 0; k < kModelKinds; ++k) {
      const auto& M = m.components[k][kGroupFace].comp;
      ASSERT_GT(M.cols(), 0);
      const Eigen::VectorXd& w = p.beta[k][kGroupFace];
      const Eigen::VectorXd normalResidual = M.transpose() * (*x[k] - M * w);
      const Eigen::VectorXd normalData = M.transpose() * *x[k];
      EXPECT_LE(normalResidual.norm(), 1e-9 * normalData.norm()) << "trial " << trial;
      EXPECT_GT(w.norm(), 0.0);
      for (int g : {kGroupBody, kGroupHand})
        EXPECT_EQ(p.beta[k][g], neutral.beta[k][g]) << "trial " << trial;
      EXPECT_LE((projectFace(m, topo, target).beta[k][kGroupFace] - w).cwiseAbs().maxCoeff(),
                1e-12 * (1.0 + w.cwiseAbs().maxCoeff()));
    }
  }
}

}  // namespace
}  // namespace panoman
