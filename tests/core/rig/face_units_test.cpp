#include "core/rig/face_units.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <set>
#include <string>

#include "core/base/error.h"
#include "core/io/template_mesh.h"
#include "core/rig/mh_body.h"
#include "core/rig/skeleton.h"
#include "core/rig/template_rig.h"

using namespace panoman;

namespace {

const std::string kAssets = PANOMAN_ASSETS_DIR;

const MakeHumanAssets& mh() {
  static const MakeHumanAssets a = loadMakeHumanAssets(kAssets + "/makehuman");
  return a;
}
const TemplateRig& rig() {
  static const TemplateRig r = buildTemplateRig(kTemplatePath, kAssets);
  return r;
}
const FaceUnits& units() {
  static const FaceUnits u(mh());
  return u;
}
const Points& heads() {
  static const Points h = units().boneHeads(
      MhBodyMaker(mh(), rig().mesh.V.col(1).minCoeff()).macroVertices(MhMacroParameters{}));
  return h;
}

int poseIndex(const std::string& name) {
  const auto& n = facePoseUnitNames();
  return static_cast<int>(std::find(n.begin(), n.end(), name) - n.begin());
}
int typeIndex(const std::string& name) {
  const auto& n = expressionUnitTypes();
  return static_cast<int>(std::find(n.begin(), n.end(), name) - n.begin());
}

double neckY() { return rig().skin.joints.rest(rig().skeleton.index("neck"), 1); }

}  // namespace

TEST(FaceUnitNames, MirrorWithinTheirListAndBack) {
  for (const auto* list : {&expressionUnitTypes(), &facePoseUnitNames()}) {
    const std::set<std::string> names(list->begin(), list->end());
    EXPECT_EQ(names.size(), list->size());
    for (const std::string& n : *list) {
      const std::string m = mirroredFaceUnitName(n);
      EXPECT_TRUE(names.count(m)) << n << " -> " << m;
      EXPECT_EQ(mirroredFaceUnitName(m), n);
    }
  }
  EXPECT_EQ(mirroredFaceUnitName("LeftEyeturnRight"), "RightEyeturnLeft");
  EXPECT_EQ(mirroredFaceUnitName("mouth-open"), "mouth-open");
  const std::vector<int> mirror = faceUnitColumnMirror();
  ASSERT_EQ(mirror.size(), faceUnitColumnNames().size());
  for (std::size_t k = 0; k < mirror.size(); ++k) {
    ASSERT_GE(mirror[k], 0);
    EXPECT_EQ(mirror[static_cast<std::size_t>(mirror[k])], static_cast<int>(k));
  }
  // No tongue unit: it moves only the tongue helper, which the template lacks.
  for (const std::string& n : facePoseUnitNames()) EXPECT_EQ(n.find("Tongue"), std::string::npos);
}

TEST(FaceUnits, NoWeightsGiveTheRestBitForBit) {
  FaceMix mix{0, Eigen::VectorXd::Zero(24), Eigen::VectorXd::Zero(51), false};
  const Points V = units().apply(mix, rig().mesh.V, heads());
  EXPECT_TRUE(V == rig().mesh.V);
}

TEST(FaceUnits, JawDropOpensTheMouthAndBarelyMovesTheBodyBelowTheNeck) {
  Eigen::VectorXd w = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(facePoseUnitNames().size()));
  w[poseIndex("JawDrop")] = 1.0;
  const Points& R = rig().mesh.V;
  const Points V = units().posed(w, R, heads());
  ASSERT_TRUE(V.allFinite());
  const Eigen::VectorXd d = (V - R).rowwise().norm();
  EXPECT_GT(d.maxCoeff(), 5e-3);  // a dropped jaw moves the chin by centimetres
  // The most moved vertex goes down, and it is on the head.
  Eigen::Index worst = 0;
  d.maxCoeff(&worst);
  EXPECT_LT(V(worst, 1), R(worst, 1));
  EXPECT_GT(R(worst, 1), neckY());
  // The artist weights of the jaw reach a little under the chin: at most half a millimetre (the
  // locality limit of issue 18) 5 cm below the neck joint, nothing 8 cm below.
  for (Eigen::Index v = 0; v < R.rows(); ++v) {
    if (R(v, 1) < neckY() - 0.05) {
      ASSERT_LT(d[v], 0.5e-3) << v;
    }
    if (R(v, 1) < neckY() - 0.08) {
      ASSERT_EQ(d[v], 0.0) << v;
    }
  }
}

TEST(FaceUnits, ExpressionUnitsAreLocalAndHalfStrengthIsHalfTheDisplacement) {
  const Points& R = rig().mesh.V;
  for (int set = 0; set < 2; ++set)
    for (int t = 0; t < static_cast<int>(expressionUnitTypes().size()); ++t) {
      const Points& D = units().unitDisplacement(set, t);
      EXPECT_GT(D.rowwise().norm().maxCoeff(), 0.5e-3) << expressionUnitTypes()[t];
      FaceMix mix{set, Eigen::VectorXd::Zero(24), Eigen::VectorXd::Zero(51), false};
      mix.units[t] = 0.5;
      EXPECT_LT((units().apply(mix, R, heads()) - R - 0.5 * D).cwiseAbs().maxCoeff(), 1e-12);
    }
}

TEST(FaceUnits, MirroringSwapsLeftAndRight) {
  const Points& R = rig().mesh.V;
  const std::vector<int> mirror = mirrorMap(R);
  const int left = typeIndex("eyebrows-left-up"), right = typeIndex("eyebrows-right-up");
  FaceMix mix{0, Eigen::VectorXd::Zero(24), Eigen::VectorXd::Zero(51), true};
  mix.units[left] = 1.0;
  const Points M = units().apply(mix, R, heads(), mirror);
  const Points& L = units().unitDisplacement(0, left);
  const Points& Rt = units().unitDisplacement(0, right);
  // The mirrored left unit is (nearly) the sculpted right one, far from the left one.
  EXPECT_LT((M - R - Rt).norm(), 0.5 * (M - R - L).norm());
  // Its label sits in the right unit's column.
  const std::vector<double> c = mix.columns();
  EXPECT_EQ(c[static_cast<std::size_t>(right)], 1.0);
  EXPECT_EQ(c[static_cast<std::size_t>(left)], 0.0);
  // Mirroring twice gives the mix back (the template is mirror symmetric).
  const Points twice = mirroredDisplacement(R, M, mirror);
  EXPECT_LT((twice - R - L).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_THROW(mirroredDisplacement(R, M, std::vector<int>(3, 0)), Error);
}

TEST(FacePoseUnitFrames, ParsesTheAssetAndRejectsBadFiles) {
  EXPECT_EQ(parseFacePoseUnitFrames(R"({"framemapping": ["Rest", "JawDrop  "]})", "t.json"),
            (std::vector<std::string>{"Rest", "JawDrop"}));
  for (const char* bad :
       {"", "[]", "{\"framemapping\": 3}", "{\"framemapping\": [\"JawDrop\"]}",
        "{\"framemapping\": [\"Rest\", 1]}", "{\"framemapping\": [\"Rest\", \" \"]}",
        "{\"framemapping\": [\"Rest\", \"A\", \"A\"]}", "{\"framemapping\": [\"Rest\""}) {
    try {
      parseFacePoseUnitFrames(bad, "t.json");
      ADD_FAILURE() << "accepted: " << bad;
    } catch (const Error& e) {
      EXPECT_EQ(std::string(e.what()).rfind("t.json: ", 0), 0u) << e.what();
    }
  }
  // Every pose unit of the project has its frame in the shipped file.
  EXPECT_NO_THROW(FaceUnits{mh()});
}
