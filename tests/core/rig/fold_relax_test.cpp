// The fold relaxation (core/rig/fold_free.h relaxFolds): a pleat (a vertex pushed into a limb,
// its triangles folded over their neighbours) is opened by smoothing only around it.
#include <gtest/gtest.h>

#include <cmath>

#include "core/base/error.h"
#include "core/geometry/topology.h"
#include "core/rig/fold_free.h"
#include "tests/support/test_meshes.h"

using namespace panoman;

TEST(FoldRelax, OpensAPleatAndLeavesTheRestAlone) {
  const TriMesh limb = testmesh::limb(3);
  const Topology topo(limb.F, static_cast<int>(limb.V.rows()), "limb");
  for (const double push : {0.5, 0.8}) {  // about 2 and 3 edge lengths (0.27)
    // One vertex pushed into the limb: the triangles around it fold over their neighbours.
    Points bent = limb.V;
    const int v = 7;
    bent.row(v) -= push * limb.V.row(v).normalized();
    ASSERT_GT(foldedEdgeList(topo, limb.V, bent).size(), 0u) << "the test needs a folded mesh";
    Points V = bent;
    FoldRelaxOptions o;
    o.maxMove_m = 10;  // this limb's units: no cap
    const FoldRelaxReport r = relaxFolds(topo, limb.V, V, o);
    EXPECT_EQ(r.before, static_cast<int>(foldedEdgeList(topo, limb.V, bent).size()));
    EXPECT_EQ(r.after, 0);
    EXPECT_TRUE(foldedEdgeList(topo, limb.V, V).empty());
    EXPECT_GT(r.rounds, 0);
    double farthest = 0;
    int moved = 0;
    for (Eigen::Index i = 0; i < V.rows(); ++i) {
      const double d = (V.row(i) - bent.row(i)).norm();
      farthest = std::max(farthest, d);
      moved += d > 0;
      // Far from the pleat nothing moves.
      if ((limb.V.row(i) - limb.V.row(v)).norm() > 1.5) {
        EXPECT_EQ(d, 0.0) << i;
      }
    }
    EXPECT_LE(moved, r.moved);
    EXPECT_NEAR(farthest, r.maxMove_m, 1e-12);
    EXPECT_LT(r.maxMove_m, push) << "the pleat opened, not the limb reshaped";

    // With a cap below what the pleat needs, no vertex moves further than the cap.
    for (const double cap : {0.05, 0.2}) {
      Points capped = bent;
      FoldRelaxOptions c;
      c.maxMove_m = cap;
      c.revertUnopened = false;
      const FoldRelaxReport rc = relaxFolds(topo, limb.V, capped, c);
      EXPECT_GT(rc.maxMove_m, 0);
      EXPECT_LE(rc.maxMove_m, cap + 1e-12);
      EXPECT_LE((capped - bent).rowwise().norm().maxCoeff(), cap + 1e-12);
      EXPECT_EQ(rc.after, static_cast<int>(foldedEdgeList(topo, limb.V, capped).size()));
      // Where the capped rounds leave a fold, reverting puts that patch back as it was.
      if (cap == 0.05) {
        EXPECT_GT(rc.after, 0) << "the test needs a fold that the cap leaves";
      }
      if (rc.after > 0) {
        Points reverted = bent;
        c.revertUnopened = true;
        const FoldRelaxReport rr = relaxFolds(topo, limb.V, reverted, c);
        EXPECT_EQ(reverted, bent);
        EXPECT_EQ(rr.after, rr.before);
        EXPECT_EQ(rr.moved, 0);
        EXPECT_EQ(rr.maxMove_m, 0);
      }
    }
  }
}

TEST(FoldRelax, AMeshWithoutFoldsIsUntouchedAndSizesAreChecked) {
  const TriMesh limb = testmesh::limb(2);
  const Topology topo(limb.F, static_cast<int>(limb.V.rows()), "limb");
  Points V = testmesh::bendAndTwist(limb.V, 0.6, 0.3);  // a gentle bend: no fold
  const Points before = V;
  const FoldRelaxReport r = relaxFolds(topo, limb.V, V);
  EXPECT_EQ(r.before, 0);
  EXPECT_EQ(r.after, 0);
  EXPECT_EQ(r.rounds, 0);
  EXPECT_EQ(V, before);
  Points fewer = V.topRows(V.rows() - 1);
  EXPECT_THROW(relaxFolds(topo, limb.V, fewer), Error);
  for (const double cap : {0.0, -1.0, std::nan("")}) {
    FoldRelaxOptions o;
    o.maxMove_m = cap;
    Points W = V;
    EXPECT_THROW(relaxFolds(topo, limb.V, W, o), Error) << cap;
  }
}
