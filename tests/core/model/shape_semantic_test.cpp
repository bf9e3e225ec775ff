#include "core/model/shape_semantic.h"

#include <gtest/gtest.h>

#include "core/base/error.h"
#include "core/io/template_mesh.h"
#include "core/model/model.h"
#include "core/model/model_eval.h"
#include "core/model/shape_pca.h"
#include "core/rig/mh_body.h"
#include "tests/support/test_meshes.h"

using namespace panoman;

TEST(SemanticFeatures, ArePartitionsOfUnity) {
  for (double g : {0.0, 0.3, 1.0})
    for (double a : {0.0, 0.1, 0.1875, 0.7, 1.0})
      for (double h : {0.0, 0.25, 0.5, 1.0}) {
        const Eigen::VectorXd f = semanticFeatures(g, a, 0.2, 0.8, h);
        ASSERT_EQ(f.size(), kSemanticFeatures);
        EXPECT_NEAR(f.sum(), 1.0, 1e-12);
        EXPECT_GE(f.minCoeff(), 0.0);
      }
  // Beyond [0, 1] the height hats extrapolate: still summing to 1.
  EXPECT_NEAR(semanticFeatures(0.5, 0.5, 0.5, 0.5, 1.4).sum(), 1.0, 1e-12);
}

TEST(BodyMeasures, HeightIsTheExtentAndWeightScalesWithVolume) {
  TriMesh s = testmesh::icosphere(3);
  EXPECT_NEAR(bodyHeightCm(s.V), 200.0, 1e-9);
  const double w = bodyWeightKg(s.V, s.F);
  EXPECT_NEAR(w, kBodyDensity_kgm3 * 4.0 / 3.0 * 3.14159265358979, 0.02 * w);  // nearly a ball
  s.V *= 0.5;
  EXPECT_NEAR(bodyWeightKg(s.V, s.F), w / 8, 1e-9 * w);
  EXPECT_NEAR(bodyHeightCm(s.V), 100.0, 1e-9);
}

TEST(SemanticShape, ParsesControlsAndRejectsBadOnes) {
  const SemanticShape s = parseSemanticShape("gender=0.2,age=40,height=175,weight=0.7", "--shape");
  EXPECT_DOUBLE_EQ(s.gender, 0.2);
  EXPECT_DOUBLE_EQ(s.ageYears, 40);
  EXPECT_DOUBLE_EQ(s.weight, 0.7);
  EXPECT_DOUBLE_EQ(s.muscle, 0.5);
  ASSERT_TRUE(s.height_cm.has_value());
  EXPECT_DOUBLE_EQ(*s.height_cm, 175);
  for (const char* bad : {"gender", "gender=", "gender=x", "size=3", "age=40cm", "age=nan"})
    EXPECT_THROW(parseSemanticShape(bad, "--shape"), Error) << bad;
}

TEST(SemanticShape, MeetsTheAskedHeightOnTheTemplateShapeSpace) {
  // A shape space of MakeHuman bodies: the PCA of 40 macro bodies about the template.
  const TriMesh t = loadTemplate();
  const MakeHumanAssets mh = loadMakeHumanAssets(std::string(PANOMAN_ASSETS_DIR) + "/makehuman");
  const MhBodyMaker maker(mh, t.V.col(1).minCoeff());
  std::vector<Points> bodies;
  std::mt19937_64 rng(11);
  for (int k = 0; k < 40; ++k) bodies.push_back(MhBodyMaker::body(maker.macroVertices(sampleMhMacro(rng))));
  PanoManModel m;
  m.shapeMean = t.V;
  m.shapeBasis = computeShapePcaAbout(bodies, t.V, kModelShapeComponents).basis;
  EXPECT_THROW(alphaFromSemantic(m, SemanticShape{}), Error);  // no map yet
  m.semanticMap = learnSemanticMap(m, mh);
  ASSERT_EQ(m.semanticMap.rows(), kModelShapeComponents);
  // Between the corners the map interpolates as MakeHuman does: a macro body of ethnic shares
  // 1/3 at in-between values is the map's shape up to the projection on 10 components and the
  // putting of the feet on the floor (which is not linear).
  MhMacroParameters p;
  p.gender = 0.3;
  p.age = 0.4;
  p.muscle = 0.7;
  p.weight = 0.2;
  p.height = 0.35;
  const Points body = MhBodyMaker::body(maker.macroVertices(p));
  const Eigen::VectorXd viaMap =
      m.semanticMap * semanticFeatures(p.gender, p.age, p.muscle, p.weight, p.height);
  EXPECT_LT((viaMap - fitAlpha(m, body)).norm(), 0.05 * fitAlpha(m, body).norm());
  SemanticShape s;
  s.ageYears = 30;
  const double own = alphaFromSemantic(m, s).height_cm;
  for (double dh : {-8.0, 0.0, 6.0}) {
    s.height_cm = own + dh;
    const SemanticAlpha a = alphaFromSemantic(m, s);
    EXPECT_NEAR(a.height_cm, *s.height_cm, 0.05) << dh;
    EXPECT_NEAR(bodyHeightCm(modelRestShape(m, a.alpha)), a.height_cm, 1e-9);
  }
  // The sliders read back what they set.
  s = SemanticShape{};
  s.gender = 0.8;
  s.ageYears = 50;
  s.muscle = 0.3;
  s.weight = 0.7;
  const SemanticAlpha a = alphaFromSemantic(m, s);
  const SemanticShape back = semanticFromAlpha(m, a.alpha);
  EXPECT_NEAR(*back.height_cm, a.height_cm, 1e-9);
  // Controls that make the same shape (the map need not be one to one): setting them again
  // gives the shape back.
  const SemanticAlpha again = alphaFromSemantic(m, back);
  EXPECT_LT((modelRestShape(m, again.alpha) - modelRestShape(m, a.alpha)).rowwise().norm().maxCoeff(),
            2e-3);
  s.ageYears = 95;
  EXPECT_THROW(alphaFromSemantic(m, s), Error);
}
