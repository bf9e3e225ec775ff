// The eyeballs and the dressing of exports (core/rig/eyes.h) on the real template and skeleton:
// the eyes sit in the sockets, move rigidly with the head, and the dressed exports carry the UVs
// and the eyes.
#include "core/rig/eyes.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <random>
#include <string>

#include "core/geometry/triangle_bvh.h"
#include "core/io/gltf_io.h"
#include "core/io/mesh_io.h"
#include "core/io/template_mesh.h"
#include "core/rig/skeleton.h"
#include "tests/support/files.h"
#include "tests/support/test_meshes.h"

using namespace panoman;
namespace fs = std::filesystem;

namespace {

struct Fixture {
  TriMesh t;
  Skeleton skeleton;
  BodyDressing dressing;
};

const Fixture& fixture() {
  static const Fixture f = [] {
    Fixture x;
    x.t = loadTemplate(kTemplatePath);
    x.skeleton = readSkeleton(std::string(PANOMAN_ASSETS_DIR) + "/skeleton.json",
                              static_cast<int>(x.t.V.rows()));
    x.dressing =
        *loadBodyDressing(PANOMAN_ASSETS_DIR, x.t.F, x.t.V,
                          Eigen::SparseMatrix<double>(x.skeleton.regressor), x.skeleton.names);
    return x;
  }();
  return f;
}

Eigen::Vector3d joint(const Points& V, const std::string& name) {
  const Fixture& f = fixture();
  return regressJoints(f.skeleton, V).row(f.skeleton.index(name)).transpose();
}

}  // namespace

TEST(Eyes, EachEyeballSitsInItsSocket) {
  const Fixture& f = fixture();
  const Points E = eyesOf(f.dressing, f.t.V);
  ASSERT_EQ(E.rows(), f.dressing.eyes.rest.V.rows());
  const TriangleBvh skin(f.t.V, f.t.F);
  for (int s = 0; s < 2; ++s) {
    SCOPED_TRACE(s == 0 ? "left" : "right");
    const Eigen::Vector3d c = joint(f.t.V, s == 0 ? "eye_l" : "eye_r");
    double radius = 0;
    int count = 0;
    for (Eigen::Index i = 0; i < E.rows(); ++i) {
      if (f.dressing.eyes.side[static_cast<std::size_t>(i)] != s) continue;
      ++count;
      radius = std::max(radius, (E.row(i).transpose() - c).norm());
      EXPECT_EQ(E(i, 0) > 0, s == 0) << "the left eye at +x, the right at -x";
    }
    ASSERT_GT(count, 0);
    // Centred at the eye joint, and smaller than half the distance between the eyes (the two
    // eyeballs stay apart), but not a speck: more than a quarter of it.
    const double half = 0.5 * (joint(f.t.V, "eye_l") - joint(f.t.V, "eye_r")).norm();
    EXPECT_LT(radius, half);
    EXPECT_GT(radius, 0.25 * half);
    // The head closes round the eye above, below, outward and behind; it looks out to the front.
    const double side = s == 0 ? 1.0 : -1.0;
    for (const Eigen::Vector3d& d : {Eigen::Vector3d(0, 1, 0), Eigen::Vector3d(0, -1, 0),
                                     Eigen::Vector3d(side, 0, 0), Eigen::Vector3d(0, 0, -1)}) {
      EXPECT_TRUE(skin.segmentHits(c, c + 0.06 * d)) << "direction " << d.transpose();
    }
    EXPECT_FALSE(skin.segmentHits(c, c + Eigen::Vector3d(0, 0, 0.06))) << "the eye looks forward";
  }
}

TEST(Eyes, MoveRigidlyWithTheBodyAndWithTheHead) {
  const Fixture& f = fixture();
  const Points rest = eyesOf(f.dressing, f.t.V);
  // A rigid motion of the whole body moves the eyes by the same motion.
  std::mt19937 rng(5);
  const Eigen::Isometry3d T = testmesh::randomRigidMotion(rng);
  const Points moved = eyesOf(f.dressing, testmesh::transformed(f.t.V, T));
  EXPECT_LT((moved - testmesh::transformed(rest, T)).cwiseAbs().maxCoeff(), 1e-9);
  // The head alone turned about the neck joint (every vertex above it, a 40 degree yaw and a
  // 15 degree nod): the eyes turn with it, rigidly.
  const Eigen::Vector3d neck = joint(f.t.V, "neck");
  const Eigen::Matrix3d R = (Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(0.26, Eigen::Vector3d::UnitX()))
                                .toRotationMatrix();
  Points posed = f.t.V;
  for (Eigen::Index v = 0; v < posed.rows(); ++v)
    if (posed(v, 1) > neck.y())
      posed.row(v) = (R * (posed.row(v).transpose() - neck) + neck).transpose();
  const Points turned = eyesOf(f.dressing, posed);
  Points want = rest;
  for (Eigen::Index i = 0; i < want.rows(); ++i)
    want.row(i) = (R * (rest.row(i).transpose() - neck) + neck).transpose();
  EXPECT_LT((turned - want).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(Eyes, ScaleWithTheHead) {
  // The body scaled by 0.6 about a point (a smaller person): the eyes are the rest eyes scaled
  // by the same similarity, so each eyeball stays in its socket.
  const Fixture& f = fixture();
  const Points rest = eyesOf(f.dressing, f.t.V);
  const Eigen::RowVector3d c(0.1, 0.9, -0.05);
  const Points small = (0.6 * (f.t.V.rowwise() - c)).rowwise() + c;
  const Points eyes = eyesOf(f.dressing, small);
  const Points want = (0.6 * (rest.rowwise() - c)).rowwise() + c;
  EXPECT_LT((eyes - want).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(Eyes, EyeNodesAreTheEyesInTheirNodesFrames) {
  // A head turned and the whole body shrunk and moved: each eye node's transform applied to its
  // vertices gives that eyeball as placeEyes puts it; the two nodes share the eyes' vertices,
  // triangles and corner UVs between them.
  const Fixture& f = fixture();
  const Eigen::Vector3d neck = joint(f.t.V, "neck");
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(0.5, Eigen::Vector3d(1, 2, 0).normalized()).toRotationMatrix();
  Points posed = f.t.V;
  for (Eigen::Index v = 0; v < posed.rows(); ++v)
    if (posed(v, 1) > neck.y())
      posed.row(v) = (R * (posed.row(v).transpose() - neck) + neck).transpose();
  posed = (0.8 * posed).rowwise() + Eigen::RowVector3d(0.2, -0.1, 0.4);
  const EyePlacement at = eyePlacementOf(f.dressing, posed);
  EXPECT_NEAR(at.scale, 0.8, 1e-9);
  const Points eyes = eyesOf(f.dressing, posed);
  const std::array<GlbPart, 2> nodes = eyeNodes(f.dressing, at);
  const EyeRig& rig = f.dressing.eyes;
  Eigen::Index vertices = 0, triangles = 0;
  for (int s = 0; s < 2; ++s) {
    const GlbPart& p = nodes[static_cast<std::size_t>(s)];
    SCOPED_TRACE(p.name);
    EXPECT_EQ(p.name, s == 0 ? "eye_l" : "eye_r");
    EXPECT_TRUE(p.childOfBody);
    EXPECT_FALSE(p.material.texturePng.empty());
    ASSERT_EQ(p.uv.corner.rows(), p.F.rows());
    EXPECT_LE((p.translation - joint(posed, s == 0 ? "eye_l" : "eye_r")).norm(), 1e-9)
        << "the node sits at the eye joint";
    // The node's vertices in the body's frame, against the eyes of that side in their order.
    Eigen::Index k = 0;
    for (Eigen::Index i = 0; i < eyes.rows(); ++i) {
      if (rig.side[static_cast<std::size_t>(i)] != s) continue;
      ASSERT_LT(k, p.V.rows());
      const Eigen::Vector3d x = p.translation + p.scale * (p.rotation * p.V.row(k).transpose());
      EXPECT_LE((x - eyes.row(i).transpose()).norm(), 1e-9) << "vertex " << i;
      ++k;
    }
    EXPECT_EQ(k, p.V.rows());
    vertices += p.V.rows();
    triangles += p.F.rows();
    EXPECT_GE(p.F.minCoeff(), 0);
    EXPECT_LT(p.F.maxCoeff(), p.V.rows());
  }
  EXPECT_EQ(vertices, rig.rest.V.rows());
  EXPECT_EQ(triangles, rig.rest.F.rows());
  // Placed at the rest body, each node is its rest eye joint, unturned and unscaled.
  const EyePlacement rest = eyePlacementOf(f.dressing, f.t.V);
  EXPECT_NEAR(rest.scale, 1.0, 1e-12);
  EXPECT_LE((rest.rotation - Eigen::Matrix3d::Identity()).norm(), 1e-9);
  EXPECT_LE((rest.centre[0] - rig.restJoint[0]).norm(), 1e-12);
}

TEST(Eyes, NoDressingForAMeshThatIsNotTheTemplate) {
  const TriMesh m = testmesh::icosphere(2);
  Eigen::SparseMatrix<double> regressor(2, m.V.rows());
  EXPECT_FALSE(
      loadBodyDressing(PANOMAN_ASSETS_DIR, m.F, m.V, regressor, {"eye_l", "eye_r"}).has_value());
  const Fixture& f = fixture();
  testfiles::expectError(
      [&] {
        loadBodyDressing("/nonexistent/assets", f.t.F, f.t.V,
                         Eigen::SparseMatrix<double>(f.skeleton.regressor), f.skeleton.names);
      },
      {"/nonexistent/assets/makehuman/3dobjs/base.obj"});
}

TEST(Eyes, DressedExportsCarryTheUvsAndTheEyes) {
  const Fixture& f = fixture();
  const fs::path dir = testfiles::freshScratch("eyes_export");
  const std::string glb = (dir / "body.glb").string(), obj = (dir / "body.obj").string();
  writeBody(glb, f.t, &f.dressing);
  writeBody(obj, f.t, &f.dressing);
  // .glb: the body through its vertex map is the template; every template vertex is covered;
  // each exported vertex's UV is one of the UVs MakeHuman gives its template vertex.
  const GlbMesh g = readGlb(glb);
  const TriMesh welded = weldByTemplateVertex(g, glb);
  EXPECT_EQ(welded.F, f.t.F);
  EXPECT_LE((welded.V - f.t.V).cwiseAbs().maxCoeff(), 1e-6);
  ASSERT_EQ(g.uv.rows(), g.V.rows());
  EXPECT_GE(g.uv.minCoeff(), -1e-6);
  EXPECT_LE(g.uv.maxCoeff(), 1.0 + 1e-6);
  for (Eigen::Index tri = 0; tri < f.t.F.rows(); ++tri)
    for (int k = 0; k < 3; ++k)
      EXPECT_LE((g.uv.row(g.F(tri, k)) - f.dressing.uv.uv.row(f.dressing.uv.corner(tri, k))).norm(),
                1e-6);
  // .obj: the same vertices in the same order (the readers ignore vt), with vt lines.
  const TriMesh o = readMesh(obj);
  EXPECT_EQ(o.V, f.t.V);
  EXPECT_EQ(o.F, f.t.F);
  const std::string text = testfiles::readFile(obj);
  EXPECT_NE(text.find("\nvt "), std::string::npos);
  const std::size_t at = text.find("\nf ");
  ASSERT_NE(at, std::string::npos);
  const std::string face = text.substr(at + 1, text.find('\n', at + 1) - at - 1);
  EXPECT_EQ(std::count(face.begin(), face.end(), '/'), 3) << "faces as v/vt: " << face;
  // Without a dressing: plain files.
  const std::string plain = (dir / "plain.glb").string();
  writeBody(plain, f.t, nullptr);
  EXPECT_EQ(readGlb(plain).V.rows(), f.t.V.rows());
}
