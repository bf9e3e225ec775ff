// The editor's GL-free parts (app/editor/): document and undo, pose files, scripts, the
// component inspector's map, the mesh worker and the exports, on a small synthetic model.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <set>

#include "app/editor/editor_app.h"
#include "app/editor/editor_doc.h"
#include "app/editor/editor_script.h"
#include "app/editor/mesh_worker.h"
#include "app/editor/posing.h"
#include "app/editor/session_file.h"
#include "core/base/error.h"
#include "core/geometry/mesh_measure.h"
#include "core/io/gltf_io.h"
#include "core/solve/fit.h"
#include "tests/support/files.h"
#include "tests/support/synthetic_model.h"
#include "tests/support/test_meshes.h"

using namespace panoman;
using namespace panoman::editor;
namespace fs = std::filesystem;
using testfiles::expectError;

namespace {

const PanoManModel& smallModel() { return testmodel::icosphereModel(); }

fs::path scratch() { return testfiles::freshScratch("editor_model"); }

/// Submits `r`, waits for the worker to finish it and returns its final result.
MeshResult settle(MeshWorker& w, const MeshRequest& r) {
  w.submit(r);
  EXPECT_TRUE(w.waitIdle(120.0));
  std::optional<MeshResult> res = w.take();
  EXPECT_TRUE(res.has_value());
  return res ? std::move(*res) : MeshResult{};
}

EditorDoc someDoc(const PanoManModel& m) {
  EditorDoc d = neutralDoc(m);
  d.params.alpha[2] = 0.5;
  d.params.beta[kKindRa][kGroupBody][1] = -0.25;
  d.handles.push_back({7, Eigen::Vector3d(0.1, 0.2, 0.3)});
  return d;
}

}  // namespace

TEST(UndoStack, UndoAndRedoWalkTheCommittedSteps) {
  const PanoManModel& m = smallModel();
  UndoStack h;
  EditorDoc d = neutralDoc(m);
  h.reset(d);
  EXPECT_FALSE(h.canUndo());
  EXPECT_FALSE(h.commit(d)) << "an unchanged document is not a step";
  std::vector<EditorDoc> states{d};
  for (int i = 0; i < 4; ++i) {
    d.params.alpha[0] = i + 1.0;
    EXPECT_TRUE(h.commit(d));
    states.push_back(d);
  }
  EditorDoc cur = d;
  for (int i = 3; i >= 0; --i) {
    ASSERT_TRUE(h.undo(cur));
    EXPECT_TRUE(cur == states[static_cast<std::size_t>(i)]);
  }
  EXPECT_FALSE(h.undo(cur));
  EXPECT_TRUE(cur == states[0]);
  ASSERT_TRUE(h.redo(cur));
  EXPECT_TRUE(cur == states[1]);
  // A new step after an undo drops the redo side.
  cur.handles.push_back({3, Eigen::Vector3d::Zero()});
  EXPECT_TRUE(h.commit(cur));
  EXPECT_FALSE(h.canRedo());
  EditorDoc back = cur;
  ASSERT_TRUE(h.undo(back));
  EXPECT_TRUE(back == states[1]);
}

TEST(UndoStack, KeepsAtMostItsLimit) {
  const PanoManModel& m = smallModel();
  UndoStack h(3);
  EditorDoc d = neutralDoc(m);
  h.reset(d);
  for (int i = 0; i < 10; ++i) {
    d.params.alpha[1] = i + 1.0;
    h.commit(d);
  }
  EXPECT_EQ(h.undoSteps(), 3u);
  EditorDoc cur = d;
  while (h.undo(cur)) {
  }
  EXPECT_EQ(cur.params.alpha[1], 7.0);
}

TEST(EditorDoc, ParamRefNamesEveryParameterAndRejectsOthers) {
  const PanoManModel& m = smallModel();
  ModelParams p = neutralParams(m);
  paramRef(p, m, "alpha.9") = 1.5;
  EXPECT_EQ(p.alpha[9], 1.5);
  paramRef(p, m, "beta.hand.rl.1") = -0.5;
  EXPECT_EQ(p.beta[kKindRl][kGroupHand][1], -0.5);
  expectError([&] { paramRef(p, m, "alpha.10"); }, {"alpha.10"});
  expectError([&] { paramRef(p, m, "beta.hand.rl.2"); }, {"beta.hand.rl.2", "out of range"});
  expectError([&] { paramRef(p, m, "beta.leg.rl.0"); }, {"beta.leg.rl.0"});
  expectError([&] { paramRef(p, m, "gamma"); }, {"gamma"});
}

TEST(SessionFile, RoundTripsDocumentAndCamera) {
  const PanoManModel& m = smallModel();
  const fs::path dir = scratch();
  SessionFile s;
  s.doc = someDoc(m);
  render::OrbitCamera cam;
  cam.target = {0.25, 1.5, -0.125};
  cam.distance_m = 2.5;
  cam.yaw_rad = 0.75;
  cam.pitch_rad = -0.5;
  s.camera = cam;
  const std::string path = (dir / "pose.json").string();
  saveSession(path, s, m);
  const SessionFile back = loadSession(path, m);
  EXPECT_TRUE(back.doc == s.doc);
  ASSERT_TRUE(back.camera.has_value());
  EXPECT_EQ(back.camera->target, cam.target);
  EXPECT_EQ(back.camera->distance_m, cam.distance_m);
  EXPECT_EQ(back.camera->yaw_rad, cam.yaw_rad);
  EXPECT_EQ(back.camera->pitch_rad, cam.pitch_rad);
  EXPECT_EQ(back.camera->fovY_rad, cam.fovY_rad);
  // No temporary is left beside it.
  int files = 0;
  for (const auto& e : fs::directory_iterator(dir)) files += e.is_regular_file();
  EXPECT_EQ(files, 1);
}

TEST(SessionFile, RejectsBadFilesWithOneLine) {
  const PanoManModel& m = smallModel();
  const fs::path dir = scratch();
  SessionFile s;
  s.doc = someDoc(m);
  const std::string good = (dir / "good.json").string();
  saveSession(good, s, m);
  const std::string text = testfiles::readFile(good);
  auto variant = [&](const std::string& name, const std::string& from, const std::string& to) {
    std::string t = text;
    const auto at = t.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    t.replace(at, from.size(), to);
    const fs::path p = dir / name;
    testfiles::writeFile(p, t);
    return p.string();
  };
  expectError([&] { loadSession((dir / "missing.json").string(), m); }, {"missing.json", "cannot read"});
  const fs::path truncated = dir / "truncated.json";
  testfiles::writeFile(truncated, text.substr(0, text.size() / 2));
  expectError([&] { loadSession(truncated.string(), m); }, {"truncated.json", "not valid JSON"});
  expectError([&] { loadSession(variant("vertex.json", "\"vertex\": 7", "\"vertex\": 100000"), m); },
              {"vertex.json", "handle 0", "out of range"});
  expectError([&] { loadSession(variant("negative.json", "\"vertex\": 7", "\"vertex\": -1"), m); },
              {"negative.json", "handle 0"});
  expectError([&] { loadSession(variant("alpha.json", "\"alpha\": [", "\"alpha\": [1,"), m); },
              {"alpha.json", "'alpha'", "11 entries"});
  expectError([&] { loadSession(variant("string.json", "0.5", "\"x\""), m); },
              {"string.json", "must be a number"});
  expectError([&] { loadSession(variant("nobeta.json", "\"beta\"", "\"beeta\""), m); },
              {"nobeta.json", "'beta'"});
  expectError([&] { loadSession(variant("format.json", "panoman-pose", "other"), m); },
              {"format.json", "format"});
  // Fuzzing regression: a number beyond double's range is nlohmann's out_of_range, which
  // escaped as a non-panoman exception.
  expectError([&] { loadSession(variant("huge.json", "\"alpha\": [", "\"alpha\": [1e999, "), m); },
              {"huge.json", "not valid JSON"});
  // A model with other component counts does not take the file.
  testmodel::SynthSizes other;
  other.k[kGroupFace] = 5;
  const PanoManModel m2 = testmodel::syntheticModel(testmesh::icosphere(2), other, 12);
  expectError([&] { loadSession(good, m2); }, {"good.json", "beta.face"});
}

TEST(EditorScript, ParsesEveryActionAndRejectsBadOnes) {
  const std::string ok = R"({"window": [640, 480], "actions": [
    {"set": "alpha.0", "value": 1}, {"slider": "beta.body.ra.0", "to": 1, "frames": 10},
    {"pin": 3}, {"pin_at": [10, 20]}, {"drag": 3, "to": [0, 1, 0], "frames": 5}, {"unpin": 3},
    {"clear_handles": true}, {"undo": 2}, {"redo": 1}, {"reset": "face"}, {"random_shape": 4},
    {"view": "side"}, {"frame": true}, {"orbit": [10, 0]}, {"zoom": 1.5}, {"wireframe": true},
    {"grid": false}, {"inspect": "hand.rl.1"}, {"inspect": null}, {"save": "p.json"},
    {"load": "p.json"}, {"export": "a.glb"}, {"export": "a.obj"},
    {"export_morphs": "m.glb", "components": ["body.rl.0"], "poses": ["p.json"]},
    {"screenshot": "s.png"}, {"wait": 3}]})";
  const EditorScript s = parseEditorScript(ok, "ok.json");
  EXPECT_EQ(s.width_px, 640);
  EXPECT_EQ(s.height_px, 480);
  ASSERT_EQ(s.actions.size(), 26u);
  EXPECT_EQ(s.actions[1].verb, "slider") << "the verb, not the alphabetically first key";
  EXPECT_EQ(s.actions[4].verb, "drag");
  EXPECT_TRUE(parseEditorScript("{}", "empty.json").actions.empty());
  auto bad = [](const std::string& text, const std::vector<std::string>& parts) {
    expectError([&] { parseEditorScript(text, "s.json"); }, parts);
  };
  bad("{", {"s.json", "not valid JSON"});
  bad("[]", {"s.json", "object"});
  bad(R"({"actoins": []})", {"s.json", "actoins"});
  bad(R"({"window": [10, 10]})", {"s.json", "window"});
  bad(R"({"actions": [{"fly": 1}]})", {"s.json", "action 0", "fly"});
  bad(R"({"actions": [{"pin": 1}, {"pin": 1, "unpin": 2}]})", {"action 1", "two actions"});
  bad(R"({"actions": [{"slider": "alpha.0", "to": 1}]})", {"action 0", "frames"});
  bad(R"({"actions": [{"drag": 1, "to": [0, 1], "frames": 3}]})", {"action 0", "'to'"});
  bad(R"({"actions": [{"pin": -3}]})", {"action 0", "'pin'"});
  bad(R"({"actions": [{"export": "a.fbx"}]})", {"action 0", ".glb"});
  bad(R"({"actions": [{"view": "back"}]})", {"action 0", "front"});
  bad(R"({"actions": [{"set": "alpha.0", "value": "x"}]})", {"action 0", "value"});
  bad(R"({"actions": [{"pin": 1, "colour": 2}]})", {"action 0", "colour"});
}

// Fuzzing regressions: keys from the file went into the message as they were (a "\n" in a key
// broke the one-line rule), and a window size beyond int wrapped into the accepted range.
TEST(EditorScript, RejectsWithOneLineMessagesAndNoWrappedSizes) {
  auto bad = [](const std::string& text, const std::vector<std::string>& parts) {
    expectError([&] { parseEditorScript(text, "s.json"); }, parts);
  };
  bad(R"({"win\ndow": [640, 480]})", {"s.json", "unknown key"});
  bad(R"({"actions": [{"pin": 1, "col\r\nour": 2}]})", {"s.json", "action 0", "unknown key"});
  bad(R"({"window": [4294967936, 800]})", {"s.json", "window"});
  bad(R"({"window": [640, 18446744073709551615]})", {"s.json", "window"});
  // A number beyond double's range is nlohmann's out_of_range, not a parse_error: it escaped.
  bad(R"({"actions": [{"zoom": 1e999}]})", {"s.json", "not valid JSON"});
}

TEST(ComponentMap, CarriesEdgeValuesToTheirVertices) {
  const PanoManModel& m = smallModel();
  for (int k = 0; k < kModelKinds; ++k)
    for (int g = 0; g < kModelGroups; ++g)
      for (int i = 0; i < m.numComponents(k, g); ++i) {
        const ComponentMap c = componentMap(m, {k, g, i});
        const Eigen::SparseMatrix<double>& M = m.components[k][g].comp;
        std::set<int> support;
        double maxAbs = 0;
        for (Eigen::SparseMatrix<double>::InnerIterator it(M, i); it; ++it) {
          maxAbs = std::max(maxAbs, std::abs(it.value()));
          if (it.value() != 0) {
            support.insert(m.edges(it.row(), 0));
            support.insert(m.edges(it.row(), 1));
            // Each endpoint shows at least this edge's magnitude.
            EXPECT_GE(c.vertexMagnitude[m.edges(it.row(), 0)], std::abs(it.value()));
          }
        }
        EXPECT_EQ(c.nonzeros, M.col(i).nonZeros());
        EXPECT_EQ(c.supportVertices, static_cast<int>(support.size()));
        EXPECT_EQ(c.maxAbs, maxAbs);
        EXPECT_EQ(c.vertexMagnitude.maxCoeff(), maxAbs);
        if (!support.empty()) {
          EXPECT_GT(c.scaleTop, 0.0);
          EXPECT_LE(c.scaleTop, maxAbs);
        }
        for (Eigen::Index v = 0; v < c.vertexMagnitude.size(); ++v)
          if (!support.count(static_cast<int>(v))) {
            EXPECT_EQ(c.vertexMagnitude[v], 0.0);
          }
      }
  expectError([&] { parseComponent("body.rl.99", m); }, {"body.rl.99", "out of range"});
  expectError([&] { parseComponent("body.xx.0", m); }, {"body.xx.0"});
  EXPECT_TRUE(parseComponent("beta.face.ra.2", m) == (ComponentRef{kKindRa, kGroupFace, 2}));
}

TEST(MeshWorker, EvaluatesTheModelWithoutHandles) {
  const PanoManModel& m = smallModel();
  MeshWorker w(m);
  MeshRequest r;
  r.doc = someDoc(m);
  r.doc.handles.clear();
  // An edit in progress gets a draft of g; the same parameters with the edit ended, the full g.
  w.submit(r);
  ASSERT_TRUE(w.waitIdle(60.0));
  const std::optional<MeshResult> draft = w.take();
  ASSERT_TRUE(draft.has_value());
  EXPECT_TRUE(draft->draft);
  EXPECT_TRUE(draft->V.allFinite());
  r.refine = true;
  const std::uint64_t id = w.submit(r);
  ASSERT_TRUE(w.waitIdle(60.0));
  const std::optional<MeshResult> res = w.take();
  ASSERT_TRUE(res.has_value());
  EXPECT_EQ(res->id, id);
  EXPECT_TRUE(res->final);
  EXPECT_FALSE(res->solved);
  EXPECT_FALSE(res->draft);
  EXPECT_TRUE(res->error.empty()) << res->error;
  const Points expected = evaluateModel(m, r.doc.params);
  EXPECT_LT((res->V - expected).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_EQ(res->N.rows(), res->V.rows());
  EXPECT_FALSE(w.take().has_value()) << "a result is taken once";
}

TEST(MeshWorker, HandlesPullTheirVerticesAndAnchorsStay) {
  const PanoManModel& m = smallModel();
  MeshWorker w(m);
  MeshRequest r;
  r.doc = neutralDoc(m);
  const Points start = settle(w, r).V;
  // Pull vertex 0 outwards by 10 % of the radius; hold the vertex farthest from it.
  int far = 0;
  for (Eigen::Index v = 0; v < start.rows(); ++v)
    if ((start.row(v) - start.row(0)).norm() > (start.row(far) - start.row(0)).norm())
      far = static_cast<int>(v);
  const Eigen::Vector3d target = 1.1 * start.row(0).transpose();
  r.doc.handles = {{0, target}};
  r.anchors = {far};
  r.refine = true;
  const std::optional<MeshResult> res = settle(w, r);
  ASSERT_TRUE(res->final);
  EXPECT_TRUE(res->solved);
  EXPECT_TRUE(res->error.empty()) << res->error;
  ASSERT_TRUE(res->V.allFinite());
  const double pulled = 0.1 * start.row(0).norm();
  EXPECT_LT((res->V.row(0).transpose() - target).norm(), 0.2 * pulled);
  EXPECT_LT((res->V.row(far) - start.row(far)).norm(), 0.2 * pulled);
}

TEST(MeshWorker, ABadRequestKeepsTheLastGoodMesh) {
  const PanoManModel& m = smallModel();
  MeshWorker w(m);
  MeshRequest r;
  r.doc = neutralDoc(m);
  const Points good = settle(w, r).V;
  r.doc.params.alpha[0] = std::nan("");
  const std::optional<MeshResult> res = settle(w, r);
  EXPECT_FALSE(res->error.empty());
  EXPECT_EQ(res->V, good);
  // And it recovers on the next good request.
  r.doc.params.alpha[0] = 0.5;
  w.submit(r);
  ASSERT_TRUE(w.waitIdle(60.0));
  EXPECT_TRUE(w.take()->error.empty());
}

TEST(EditorState, MorphExportHoldsTheRestMeshAndOneTargetPerEntry) {
  const PanoManModel& m = smallModel();
  const fs::path dir = scratch();
  EditorState s;
  s.model = std::make_unique<PanoManModel>(m);
  s.doc = someDoc(*s.model);
  s.V = s.model->shapeMean;
  // A pose file as a second kind of target.
  SessionFile pose;
  pose.doc = neutralDoc(*s.model);
  pose.doc.params.beta[kKindRl][kGroupFace][0] = 0.7;
  const std::string posePath = (dir / "smile.json").string();
  saveSession(posePath, pose, *s.model);
  const std::string out = (dir / "morphs.glb").string();
  exportMorphs(s, out, {"body.ra.1", "hand.rl.0"}, {posePath});
  const GlbMesh g = readGlb(out);
  ModelParams rest = neutralParams(*s.model);
  rest.alpha = s.doc.params.alpha;
  EXPECT_LT((g.V - evaluateModel(*s.model, rest)).cwiseAbs().maxCoeff(), 1e-5);
  ASSERT_EQ(g.targets.size(), 3u);
  EXPECT_EQ(g.targetNames, (std::vector<std::string>{"body.ra.1", "hand.rl.0", "smile"}));
  ModelParams p = rest;
  p.beta[kKindRa][kGroupBody][1] = 1.0;
  EXPECT_LT((g.targets[0] - evaluateModel(*s.model, p)).cwiseAbs().maxCoeff(), 1e-5);
  ModelParams q = pose.doc.params;
  q.alpha = rest.alpha;
  EXPECT_LT((g.targets[2] - evaluateModel(*s.model, q)).cwiseAbs().maxCoeff(), 1e-5);
  // A bad entry writes nothing.
  const std::string bad = (dir / "bad.glb").string();
  expectError([&] { exportMorphs(s, bad, {"body.ra.1", "body.ra.99"}, {}); }, {"body.ra.99"});
  expectError([&] { exportMorphs(s, bad, {}, {(dir / "none.json").string()}); }, {"none.json"});
  expectError([&] { exportMorphs(s, (dir / "m.obj").string(), {"body.ra.1"}, {}); }, {"m.obj", ".glb"});
  EXPECT_FALSE(fs::exists(bad));
}

TEST(EditorState, HandleEditsAreUndoSteps) {
  const PanoManModel& m = smallModel();
  EditorState s;
  s.model = std::make_unique<PanoManModel>(m);
  s.doc = neutralDoc(*s.model);
  s.history.reset(s.doc);
  s.V = s.model->shapeMean;
  pinVertex(s, 5);
  ASSERT_EQ(s.doc.handles.size(), 1u);
  EXPECT_EQ(s.doc.handles[0].target, s.V.row(5).transpose()) << "pinned where it is";
  pinVertex(s, 5);
  EXPECT_EQ(s.doc.handles.size(), 1u) << "pinning a pinned vertex selects it";
  beginHandleDrag(s, 0);
  for (int i = 1; i <= 5; ++i) dragHandleTo(s, s.V.row(5).transpose() + Eigen::Vector3d(0, 0.01 * i, 0));
  endHandleDrag(s);
  EXPECT_EQ(s.history.undoSteps(), 2u) << "a whole drag is one step";
  expectError([&] { pinVertex(s, s.model->numVertices()); }, {"out of range"});
  ASSERT_TRUE(undo(s));
  EXPECT_EQ(s.doc.handles[0].target, s.V.row(5).transpose());
  ASSERT_TRUE(undo(s));
  EXPECT_TRUE(s.doc.handles.empty());
  ASSERT_TRUE(redo(s));
  EXPECT_EQ(s.doc.handles.size(), 1u);
}

TEST(Autosave, WritesChangesWhenDueAndOffersThemAfterAnUncleanEnd) {
  const PanoManModel& m = smallModel();
  const fs::path dir = scratch();
  EditorState s;
  s.model = std::make_unique<PanoManModel>(m);
  s.doc = neutralDoc(*s.model);
  s.history.reset(s.doc);
  s.V = s.model->shapeMean;
  s.autosavePath = (dir / "state" / "autosave.json").string();
  s.autosaveInterval_s = 60.0;
  EXPECT_FALSE(autosaveIfDue(s, 100.0)) << "an untouched session has nothing to save";
  s.doc.params.alpha[3] = 0.75;
  commit(s);
  EXPECT_FALSE(autosaveIfDue(s, 30.0)) << "not due yet";
  EXPECT_TRUE(autosaveIfDue(s, 61.0));
  EXPECT_TRUE(fs::exists(s.autosavePath));
  EXPECT_FALSE(autosaveIfDue(s, 200.0)) << "unchanged since the last autosave";
  pinVertex(s, 4);
  EXPECT_FALSE(autosaveIfDue(s, 100.0)) << "the interval counts from the last write";
  EXPECT_TRUE(autosaveIfDue(s, 130.0));

  // A new editor finds it (the first one ended without removeAutosave) and offers it.
  EditorState t;
  t.model = std::make_unique<PanoManModel>(m);
  t.doc = neutralDoc(*t.model);
  t.history.reset(t.doc);
  t.V = t.model->shapeMean;
  t.autosavePath = s.autosavePath;
  findAutosave(t);
  ASSERT_TRUE(t.restoreOffer.has_value());
  EXPECT_TRUE(t.restoreOffer->doc == s.doc);
  EXPECT_FALSE(autosaveIfDue(t, 1000.0)) << "no autosave over an unanswered offer";
  removeAutosave(t);
  EXPECT_TRUE(fs::exists(s.autosavePath)) << "an unanswered offer stays on disk";
  acceptRestore(t, true);
  EXPECT_TRUE(t.doc == s.doc);
  EXPECT_EQ(t.history.undoSteps(), 1u) << "restoring is one undo step";
  removeAutosave(t);
  EXPECT_FALSE(fs::exists(s.autosavePath)) << "a clean exit removes it";

  // Discarding removes it; a damaged autosave is not offered.
  s.autosavedDoc.reset();  // as if the document had changed again
  ASSERT_TRUE(autosaveIfDue(s, 1000.0));
  findAutosave(t);
  ASSERT_TRUE(t.restoreOffer.has_value());
  acceptRestore(t, false);
  EXPECT_FALSE(fs::exists(s.autosavePath));
  testfiles::writeFile(s.autosavePath, "{\"alpha\": [1, 2");
  findAutosave(t);
  EXPECT_FALSE(t.restoreOffer.has_value());
  EXPECT_NE(t.status.find("autosave.json"), std::string::npos) << t.status;
}

TEST(MeshWorker, AFoldingEvaluationKeepsTheLastGoodMesh) {
  const PanoManModel& m = smallModel();
  const Topology topo(m.faces, m.numVertices());
  const Points rest = modelRestShape(m, Eigen::VectorXd::Zero(kModelShapeComponents));
  // Find parameters whose mesh folds: the RA components pushed far outside their range, as the
  // worker's refining evaluator (warm-started from the neutral mesh it shows first) evaluates them.
  ModelParams bad = neutralParams(m);
  bool found = false;
  for (double w : {5.0, 20.0, 80.0, 300.0}) {
    bad.beta[kKindRa][kGroupBody].setConstant(w);
    ModelEvaluator ev(m, interactiveReconstructorOptions());
    ev.evaluate(neutralParams(m));
    if (invertedTriangleFraction(topo, rest, ev.evaluate(bad)) > kFitMaxFolds) {
      found = true;
      break;
    }
  }
  ASSERT_TRUE(found) << "no folding parameters on the test model";
  MeshWorker w(m);
  MeshRequest r;
  r.doc = neutralDoc(m);
  r.refine = true;
  const Points good = settle(w, r).V;
  r.doc.params = bad;
  const std::optional<MeshResult> res = settle(w, r);
  EXPECT_NE(res->error.find("fold"), std::string::npos) << res->error;
  EXPECT_EQ(res->V, good);
}

TEST(EditorState, SemanticControlsFollowAlphaAndSetIt) {
  EditorState s;
  s.model = std::make_unique<PanoManModel>(smallModel());
  s.doc = neutralDoc(*s.model);
  s.history.reset(s.doc);
  // Without a semantic map: the body's measures only; setting controls changes nothing.
  syncSemantic(s);
  const Points rest = modelRestShape(*s.model, s.doc.params.alpha);
  EXPECT_DOUBLE_EQ(s.bodyHeight_cm, bodyHeightCm(rest));
  EXPECT_DOUBLE_EQ(s.bodyWeight_kg, bodyWeightKg(rest, s.model->faces));
  s.semantic.gender = 1;
  applySemantic(s);
  EXPECT_TRUE(s.doc.params.alpha.isZero());

  // With a map: the controls set alpha through it, and read back from an alpha set otherwise.
  std::mt19937 rng(5);
  s.model->semanticMap = testmodel::randomDense(kModelShapeComponents, kSemanticFeatures, 0.5, rng);
  s.semantic = SemanticShape{};
  s.semantic.gender = 0.9;
  s.semantic.ageYears = 60;
  applySemantic(s);
  const Eigen::VectorXd expected =
      s.model->semanticMap * semanticFeatures(0.9, mhAgeFromYears(60), 0.5, 0.5, 0.5);
  EXPECT_LT((s.doc.params.alpha - expected).norm(), 1e-12);
  EXPECT_TRUE(s.docDirty);
  syncSemantic(s);  // alpha came from the controls: they stay as the user set them
  EXPECT_DOUBLE_EQ(s.semantic.gender, 0.9);
  EXPECT_DOUBLE_EQ(s.semantic.ageYears, 60);
  s.doc.params.alpha[0] += 0.5;  // a component slider moves
  syncSemantic(s);
  ASSERT_TRUE(s.semantic.height_cm.has_value());
  EXPECT_DOUBLE_EQ(*s.semantic.height_cm, bodyHeightCm(modelRestShape(*s.model, s.doc.params.alpha)));
  EXPECT_EQ(s.semanticAlpha, s.doc.params.alpha);
}

// Issue 19: the joint angles are part of the document: compared, undone, saved and loaded, and
// an older file without them loads as a pose by beta.
TEST(EditorDoc, JointAnglesAreStateUndoStepsAndRoundTrip) {
  const PanoManModel& m = smallModel();  // joints "pelvis", "épaule_l", "手"
  EditorDoc a = neutralDoc(m);
  EditorDoc b = a;
  b.jointsDeg["épaule_l"] = Eigen::Vector3d(10, -5, 2.5);
  EXPECT_FALSE(a == b);
  UndoStack h;
  h.reset(a);
  EXPECT_TRUE(h.commit(b));
  EditorDoc cur = b;
  ASSERT_TRUE(h.undo(cur));
  EXPECT_TRUE(cur.jointsDeg.empty());
  ASSERT_TRUE(h.redo(cur));
  EXPECT_TRUE(cur == b);

  const fs::path dir = scratch();
  SessionFile s;
  s.doc = someDoc(m);
  const std::string plain = (dir / "plain.json").string();
  saveSession(plain, s, m);
  EXPECT_EQ(testfiles::readFile(plain).find("\"joints\""), std::string::npos)
      << "a pose by beta writes no joints";
  EXPECT_TRUE(loadSession(plain, m).doc.jointsDeg.empty());
  s.doc.jointsDeg = b.jointsDeg;
  s.doc.jointsDeg["pelvis"] = Eigen::Vector3d(0, 90, -0.125);
  const std::string posed = (dir / "posed.json").string();
  saveSession(posed, s, m);
  EXPECT_TRUE(loadSession(posed, m).doc == s.doc);

  const std::string text = testfiles::readFile(posed);
  auto variant = [&](const std::string& name, const std::string& from, const std::string& to) {
    std::string t = text;
    const auto at = t.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    t.replace(at, from.size(), to);
    const fs::path p = dir / name;
    testfiles::writeFile(p, t);
    return p.string();
  };
  expectError([&] { loadSession(variant("name.json", "\"pelvis\"", "\"hip\""), m); },
              {"name.json", "'joints.hip'", "not a joint"});
  expectError([&] { loadSession(variant("count.json", "\"pelvis\": [", "\"pelvis\": [1,"), m); },
              {"count.json", "'joints.pelvis'", "4 entries"});
  expectError([&] { loadSession(variant("type.json", "\"joints\": {", "\"joints\": [{"), m); },
              {"type.json"});
  SessionFile far = s;
  far.doc.jointsDeg["pelvis"] = Eigen::Vector3d(400, 0, 0);
  const std::string farPath = (dir / "far.json").string();
  saveSession(farPath, far, m);
  expectError([&] { loadSession(farPath, m); }, {"far.json", "'joints.pelvis'", "360"});

  // The pelvis handle's root offset: part of the document, saved with the joints only.
  SessionFile moved = s;
  moved.doc.rootOffset_m = Eigen::Vector3d(0.25, -0.125, 0.5);
  EXPECT_FALSE(moved.doc == s.doc);
  const std::string movedPath = (dir / "moved.json").string();
  saveSession(movedPath, moved, m);
  EXPECT_TRUE(loadSession(movedPath, m).doc == moved.doc);
  EXPECT_EQ(testfiles::readFile(posed).find("root_offset_m"), std::string::npos)
      << "no offset, none written";
  const std::string movedText = testfiles::readFile(movedPath);
  const auto jointsAt = movedText.find("\"joints\"");
  ASSERT_NE(jointsAt, std::string::npos);
  std::string noJoints = movedText;
  noJoints.replace(jointsAt, 8, "\"jointz\"");
  testfiles::writeFile(dir / "offset-alone.json", noJoints);
  expectError([&] { loadSession((dir / "offset-alone.json").string(), m); }, {"offset-alone.json"});
  SessionFile farther = moved;
  farther.doc.rootOffset_m.x() = 1e3;
  saveSession(farPath, farther, m);
  expectError([&] { loadSession(farPath, m); }, {"far.json", "'root_offset_m'", "100 m"});
}

TEST(Posing, MirroredAnglesSwapSidesAndMirrorTwiceIsTheIdentity) {
  const std::vector<std::string> names = {"root", "spine", "upperarm_l", "upperarm_r", "hand_l"};
  std::map<std::string, Eigen::Vector3d> d;
  d["spine"] = Eigen::Vector3d(10, 20, -30);
  d["upperarm_l"] = Eigen::Vector3d(40, 5, 6);
  d["hand_l"] = Eigen::Vector3d(-7, 8, 9);
  d["unknown"] = Eigen::Vector3d(1, 1, 1);
  const auto once = mirroredAngles(d, names);
  EXPECT_EQ(once.count("unknown"), 0u) << "names the skeleton lacks are dropped";
  ASSERT_EQ(once.count("upperarm_r"), 1u);
  EXPECT_EQ(once.at("upperarm_r"), d["upperarm_l"]) << "the same numbers are the mirror image";
  EXPECT_EQ(once.count("upperarm_l"), 0u) << "the left arm is at rest in the mirror image";
  // hand_r is not a joint: hand_l has no partner and is mirrored as a midline joint.
  EXPECT_EQ(once.at("hand_l"), Eigen::Vector3d(-7, -8, -9));
  EXPECT_EQ(once.at("spine"), Eigen::Vector3d(10, -20, 30));
  d.erase("unknown");
  const auto twice = mirroredAngles(mirroredAngles(d, names), names);
  EXPECT_EQ(twice, d);
}

TEST(EditorScript, ParsesThePosingActionsAndRejectsBadOnes) {
  const std::string ok = R"({"actions": [
    {"rotate_joint": "lowerarm_l", "angles": [60, 0, 0]},
    {"rotate_joint": "lowerarm_l", "angles": [90, 0, 0], "drag": true, "frames": 12},
    {"select_joint": "head"}, {"select_joint": null}, {"preset": "T-pose"},
    {"preset": "fist_l", "amount": 0.5}, {"mirror": "pose"}, {"mirror": "left_to_right"},
    {"mirror": "right_to_left"}, {"symmetric": true}, {"skeleton": true, "xray": false},
    {"save_pose": "mine"}, {"ik": "hand_l", "by": [0.1, 0.2, 0]},
    {"ik": "pelvis", "to": [0, 0.9, 0], "frames": 5}]})";
  const EditorScript s = parseEditorScript(ok, "ok.json");
  ASSERT_EQ(s.actions.size(), 14u);
  EXPECT_EQ(s.actions[13].verb, "ik");
  EXPECT_EQ(s.actions[1].verb, "rotate_joint") << "'drag' is rotate_joint's argument here";
  auto bad = [](const std::string& text, const std::vector<std::string>& parts) {
    expectError([&] { parseEditorScript(text, "s.json"); }, parts);
  };
  bad(R"({"actions": [{"rotate_joint": "x"}]})", {"s.json", "action 0", "'angles'"});
  bad(R"({"actions": [{"rotate_joint": "x", "angles": [1, 2]}]})", {"action 0", "'angles'"});
  bad(R"({"actions": [{"rotate_joint": "x", "angles": [1, 2, 3], "drag": 1}]})",
      {"action 0", "'drag'"});
  bad(R"({"actions": [{"rotate_joint": "", "angles": [1, 2, 3]}]})", {"action 0", "rotate_joint"});
  bad(R"({"actions": [{"preset": "T-pose", "amount": 2}]})", {"action 0", "'amount'"});
  bad(R"({"actions": [{"mirror": "up"}]})", {"action 0", "'mirror'", "left_to_right"});
  bad(R"({"actions": [{"symmetric": "yes"}]})", {"action 0", "'symmetric'"});
  bad(R"({"actions": [{"skeleton": true, "xray": 1}]})", {"action 0", "'xray'"});
  bad(R"({"actions": [{"ik": "elbow_l", "by": [0, 0, 0]}]})", {"action 0", "'ik'", "hand_l"});
  bad(R"({"actions": [{"ik": "head"}]})", {"action 0", "'to'", "'by'"});
  bad(R"({"actions": [{"ik": "head", "by": [0, 0]}]})", {"action 0", "'by'"});
  bad(R"({"actions": [{"ik": "head", "to": [0, 1, 0], "frames": 0}]})", {"action 0", "'frames'"});
}

// Issue 19, item 6: a component's name stands beside its id, which stays as it is.
TEST(EditorState, ComponentLabelsShowTheNameBesideTheId) {
  EditorState s;
  s.model = std::make_unique<PanoManModel>(smallModel());
  const ComponentRef c{kKindRa, kGroupBody, 1};
  EXPECT_EQ(componentLabel(s, c), "body.ra.1");  // before the names arrive
  s.componentNames[kKindRa][kGroupBody] = {"right hip · bend", "left elbow · bend"};
  EXPECT_EQ(componentLabel(s, c), "body.ra.1 · left elbow · bend");
  EXPECT_EQ(componentLabel(s, ComponentRef{kKindRa, kGroupBody, 2}), "body.ra.2");
  EXPECT_EQ(parseComponent("body.ra.1", *s.model), c);
}
