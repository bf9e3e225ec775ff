#include "app/editor/editor_app.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <random>
#include <set>
#include <sstream>

#include "app/editor/posing.h"
#include "app/editor/session_file.h"
#include "core/base/error.h"
#include "core/io/gltf_io.h"
#include "core/io/makehuman_assets.h"
#include "core/io/mesh_io.h"
#include "core/rig/template_rig.h"
#include "render/picking.h"

namespace panoman::editor {

namespace {

int groupIndex(const std::string& s) {
  for (int g = 0; g < kModelGroups; ++g)
    if (s == kModelGroupNames[g]) return g;
  return -1;
}
int kindIndex(const std::string& s) {
  for (int k = 0; k < kModelKinds; ++k)
    if (s == kModelKindNames[k]) return k;
  return -1;
}

glm::dvec3 toGlm(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

// The soles: the lowest vertices of the neutral mesh (within 3 cm of the lowest), at most 24,
// spread evenly over them.
std::vector<int> soleVertices(const Points& V) {
  if (V.rows() == 0) return {};
  const double lo = V.col(1).minCoeff();
  std::vector<int> all;
  for (Eigen::Index i = 0; i < V.rows(); ++i)
    if (V(i, 1) < lo + 0.03) all.push_back(static_cast<int>(i));
  std::vector<int> out;
  const std::size_t n = std::min<std::size_t>(24, all.size());
  for (std::size_t k = 0; k < n; ++k) out.push_back(all[k * all.size() / n]);
  return out;
}

}  // namespace

std::string componentName(const ComponentRef& c) {
  return std::string(kModelGroupNames[c.group]) + "." + kModelKindNames[c.kind] + "." +
         std::to_string(c.index);
}

ComponentRef parseComponent(const std::string& name, const PanoManModel& model) {
  std::string n = name;
  if (n.rfind("beta.", 0) == 0) n = n.substr(5);
  std::vector<std::string> parts;
  std::stringstream ss(n);
  for (std::string p; std::getline(ss, p, '.');) parts.push_back(p);
  ComponentRef c;
  if (parts.size() != 3 || (c.group = groupIndex(parts[0])) < 0 ||
      (c.kind = kindIndex(parts[1])) < 0 || parts[2].empty() ||
      parts[2].find_first_not_of("0123456789") != std::string::npos || parts[2].size() > 6)
    throw Error("component '" + name + "': expected GROUP.KIND.INDEX, e.g. body.rl.3");
  c.index = std::stoi(parts[2]);
  if (c.index >= model.numComponents(c.kind, c.group))
    throw Error("component '" + name + "': index out of range [0, " +
                std::to_string(model.numComponents(c.kind, c.group)) + ")");
  return c;
}

ComponentMap componentMap(const PanoManModel& model, const ComponentRef& c) {
  ComponentMap m;
  m.vertexMagnitude = Eigen::VectorXd::Zero(model.numVertices());
  const Eigen::SparseMatrix<double>& M = model.components[c.kind][c.group].comp;
  std::vector<char> touched(static_cast<std::size_t>(model.numVertices()), 0);
  for (Eigen::SparseMatrix<double>::InnerIterator it(M, c.index); it; ++it) {
    const double a = std::abs(it.value());
    ++m.nonzeros;
    m.maxAbs = std::max(m.maxAbs, a);
    if (a == 0) continue;
    for (int e = 0; e < 2; ++e) {
      const int v = model.edges(it.row(), e);
      m.vertexMagnitude[v] = std::max(m.vertexMagnitude[v], a);
      touched[static_cast<std::size_t>(v)] = 1;
    }
  }
  m.supportVertices = static_cast<int>(std::count(touched.begin(), touched.end(), 1));
  std::vector<double> support;
  for (Eigen::Index v = 0; v < m.vertexMagnitude.size(); ++v)
    if (m.vertexMagnitude[v] > 0) support.push_back(m.vertexMagnitude[v]);
  if (!support.empty()) {
    const std::size_t k = (support.size() - 1) * 95 / 100;
    std::nth_element(support.begin(), support.begin() + static_cast<std::ptrdiff_t>(k), support.end());
    m.scaleTop = support[k];
  }
  return m;
}

void openModel(EditorState& s, const std::string& path, std::function<void()> notify) {
  s.modelPath = path;
  if (s.faceControls.valid()) s.faceControls.wait();  // it reads the model about to go
  if (s.posingAssets.valid()) s.posingAssets.wait();
  s.faceControls = {};
  s.timeline = TimelineState{};  // its player uses the model about to go
  s.worker.reset();
  s.model.reset();
  s.dressing.reset();
  try {
    if (!std::filesystem::exists(path))
      throw Error(path + ": no model there. Build the built-in model with `build/bin/panoman "
                  "build-model` (about 12 minutes), or pass a model file");
    s.model = std::make_unique<PanoManModel>(loadModel(path));
    s.dressing = loadBodyDressing(defaultAssetsDir(), s.model->faces, s.model->shapeMean,
                                  s.model->jointRegressor, s.model->jointNames);
  } catch (const std::exception& e) {
    s.modelError = e.what();
    if (std::string(e.what()).find("build-model") == std::string::npos)
      s.modelError += " (rebuild it with `build/bin/panoman build-model`)";
    s.model.reset();
    s.dressing.reset();
    return;
  }
  s.modelError.clear();
  for (auto& l : s.faceLabels) l.clear();
  s.facePresets.clear();
  if (s.model->numVertices() == kMhBodyVertexCount) {
    // Labels and presets come from MakeHuman's face units; without them the ids stand alone.
    const PanoManModel* model = s.model.get();
    s.faceControls = std::async(std::launch::async, [model, path] {
      EditorState::FaceControls c;
      try {
        const MakeHumanAssets mh = loadMakeHumanAssets(defaultAssetsDir() + "/makehuman");
        const Topology topo(model->faces, model->numVertices(), path);
        for (const FaceComponentLabel& l :
             labelFaceComponents(*model, topo, faceUnitTargets(model->shapeMean, mh)))
          c.labels[l.id.find(".rl.") != std::string::npos ? kKindRl : kKindRa].push_back(l.label);
        c.presets = faceExpressionPresets(*model, topo, mh);
      } catch (const std::exception& e) {
        c.error = std::string("face labels unavailable: ") + e.what();
      }
      return c;
    });
  }
  s.doc = neutralDoc(*s.model);
  s.history.reset(s.doc);
  // alpha = 0 and neutral beta give the template (issue 4's invariant): the first frame shows
  // the mean shape at once while the worker evaluates.
  s.V = s.model->shapeMean;
  s.N = Points();
  s.meshDirty = true;
  s.footCandidates = soleVertices(s.model->shapeMean);
  s.groundY_m = s.model->shapeMean.col(1).minCoeff();
  s.worker = std::make_unique<MeshWorker>(*s.model, std::move(notify));
  s.docDirty = true;
  s.activeHandle = -1;
  s.coloured.reset();
  startPosing(s);
  frameAll(s);
}

void submitIfDirty(EditorState& s) {
  if (!s.docDirty || !s.worker) return;
  MeshRequest r;
  r.doc = s.doc;
  r.refine = s.refineNext;
  if (s.keepFeet && !s.doc.handles.empty()) {
    for (int v : s.footCandidates) {
      bool near = false;
      for (const EditorHandle& h : s.doc.handles) {
        if (h.vertex == v) near = true;
        if (h.vertex < s.V.rows() && v < s.V.rows() &&
            (s.V.row(h.vertex) - s.V.row(v)).norm() < 0.35)
          near = true;
        if ((h.target - s.V.row(v).transpose()).norm() < 0.35) near = true;
      }
      if (!near) r.anchors.push_back(v);
    }
  }
  s.lastSubmitted = s.worker->submit(std::move(r));
  s.docDirty = false;
  s.refineNext = false;
}

bool takeFaceControls(EditorState& s, bool wait) {
  if (!s.faceControls.valid()) return false;
  if (!wait && s.faceControls.wait_for(std::chrono::seconds(0)) != std::future_status::ready)
    return false;
  EditorState::FaceControls c = s.faceControls.get();
  for (int k = 0; k < kModelKinds; ++k) s.faceLabels[k] = std::move(c.labels[k]);
  s.facePresets = std::move(c.presets);
  if (!c.error.empty()) s.status = c.error;
  return true;
}

bool takeResult(EditorState& s) {
  takeFaceControls(s);
  takePosing(s);
  if (!s.worker) return false;
  std::optional<MeshResult> r = s.worker->take();
  if (!r) return false;
  // The worker's errors (a fold, a non-finite result) are shown in the viewport's overlay, not
  // as a dialog: they come while a slider or handle moves and clear with the next good mesh.
  s.warning = r->error;
  if (!r->error.empty()) s.status = "kept the last good mesh: " + r->error;
  if (r->V.rows() == s.model->numVertices() && r->V.allFinite()) {
    s.V = std::move(r->V);
    s.N = std::move(r->N);
    s.meshDirty = true;
    updateSkeletonJoints(s, r->joints);
  }
  s.shownRequest = r->id;
  if (r->eval_ms > 0) s.times.eval_ms = r->eval_ms;
  if (r->solved) s.times.solve_ms = r->solve_ms;
  return true;
}

void changed(EditorState& s) { s.docDirty = true; }

void commit(EditorState& s) {
  // An edit ended: record it and have the worker finish the mesh (full g, drag refinement).
  s.history.commit(s.doc);
  s.refineNext = true;
  s.docDirty = true;
}

bool undo(EditorState& s) {
  if (!s.history.undo(s.doc)) return false;
  s.activeHandle = -1;
  s.docDirty = true;
  s.refineNext = true;
  return true;
}

bool redo(EditorState& s) {
  if (!s.history.redo(s.doc)) return false;
  s.activeHandle = -1;
  s.docDirty = true;
  s.refineNext = true;
  return true;
}

void pinVertex(EditorState& s, int vertex) {
  if (!s.model) return;
  if (vertex < 0 || vertex >= s.model->numVertices())
    throw Error("vertex " + std::to_string(vertex) + " is out of range [0, " +
                std::to_string(s.model->numVertices()) + ")");
  for (std::size_t i = 0; i < s.doc.handles.size(); ++i)
    if (s.doc.handles[i].vertex == vertex) {
      s.activeHandle = static_cast<int>(i);
      return;
    }
  s.doc.handles.push_back({vertex, s.V.row(vertex).transpose()});
  s.activeHandle = static_cast<int>(s.doc.handles.size()) - 1;
  changed(s);
  commit(s);
}

void removeHandle(EditorState& s, int index) {
  if (index < 0 || index >= static_cast<int>(s.doc.handles.size())) return;
  s.doc.handles.erase(s.doc.handles.begin() + index);
  s.activeHandle = -1;
  changed(s);
  commit(s);
}

void clearHandles(EditorState& s) {
  if (s.doc.handles.empty()) return;
  s.doc.handles.clear();
  s.activeHandle = -1;
  changed(s);
  commit(s);
}

void beginHandleDrag(EditorState& s, int index) {
  s.activeHandle = index;
  s.draggingHandle = true;
  s.dragAnchor = toGlm(s.doc.handles[static_cast<std::size_t>(index)].target);
}

void dragHandleTo(EditorState& s, const Eigen::Vector3d& target) {
  if (s.activeHandle < 0 || s.activeHandle >= static_cast<int>(s.doc.handles.size())) return;
  if (!target.allFinite()) return;
  s.doc.handles[static_cast<std::size_t>(s.activeHandle)].target = target;
  changed(s);
}

void endHandleDrag(EditorState& s) {
  if (!s.draggingHandle) return;
  s.draggingHandle = false;
  s.refineNext = true;
  s.docDirty = true;
  commit(s);
}

void setWindowSize(EditorState& s, int width_px, int height_px) {
  s.window_w = std::max(1, width_px);
  s.window_h = std::max(1, height_px);
  s.viewport_x = s.model && s.window_w >= kPanelWidth + 200 ? kPanelWidth : 0;
  s.viewport_w = std::max(1, s.window_w - s.viewport_x);
  s.viewport_h = s.window_h;
}

int pickVertex(const EditorState& s, double x_px, double y_px) {
  if (!s.model || s.V.rows() == 0) return -1;
  const render::Ray ray = render::pickRay(s.camera, x_px, y_px, s.viewport_w, s.viewport_h);
  const auto hit = render::pickMesh(s.V, s.model->faces, ray);
  return hit ? hit->vertex : -1;
}

void syncSemantic(EditorState& s) {
  if (!s.model) return;
  const Eigen::VectorXd& a = s.doc.params.alpha;
  if (s.semanticAlpha.size() == a.size() && s.semanticAlpha == a) return;
  const Points rest = modelRestShape(*s.model, a);
  s.bodyHeight_cm = bodyHeightCm(rest);
  s.bodyWeight_kg = bodyWeightKg(rest, s.model->faces);
  if (s.model->semanticMap.rows() > 0) s.semantic = semanticFromAlpha(*s.model, a);
  s.semanticAlpha = a;
}

void applySemantic(EditorState& s) {
  if (!s.model || s.model->semanticMap.rows() == 0) return;
  const SemanticAlpha r = alphaFromSemantic(*s.model, s.semantic);
  s.doc.params.alpha = r.alpha;
  const Points rest = modelRestShape(*s.model, r.alpha);
  s.bodyHeight_cm = bodyHeightCm(rest);
  s.bodyWeight_kg = bodyWeightKg(rest, s.model->faces);
  s.semanticAlpha = r.alpha;  // keep the controls as the user set them
  changed(s);
}

void resetParams(EditorState& s, const std::string& which) {
  if (!s.model) return;
  const ModelParams neutral = neutralParams(*s.model);
  if (which == "all" || which == "shape") s.doc.params.alpha = neutral.alpha;
  for (int g = 0; g < kModelGroups; ++g)
    if (which == "all" || which == kModelGroupNames[g])
      for (int k = 0; k < kModelKinds; ++k) s.doc.params.beta[k][g] = neutral.beta[k][g];
  if (which == "all") {
    s.doc.handles.clear();
    s.doc.jointsDeg.clear();
    s.doc.rootOffset_m.setZero();
  }
  s.activeHandle = -1;
  changed(s);
  commit(s);
}

std::string componentLabel(const EditorState& s, const ComponentRef& c) {
  std::string n = componentName(c);
  if (c.group == kGroupFace && c.index < static_cast<int>(s.faceLabels[c.kind].size()))
    n += " " + s.faceLabels[c.kind][static_cast<std::size_t>(c.index)];
  const auto& names = s.componentNames[c.kind][c.group];
  if (c.index < static_cast<int>(names.size()) && !names[static_cast<std::size_t>(c.index)].empty())
    n += " · " + names[static_cast<std::size_t>(c.index)];
  return n;
}

void applyFacePreset(EditorState& s, int index, double strength) {
  if (!s.model) return;
  if (index < 0 || index >= static_cast<int>(s.facePresets.size()))
    throw Error("face preset " + std::to_string(index) + ": no such preset");
  const ModelParams neutral = neutralParams(*s.model);
  for (int k = 0; k < kModelKinds; ++k)
    s.doc.params.beta[k][kGroupFace] = neutral.beta[k][kGroupFace];
  applyBetaPreset(*s.model, s.facePresets[static_cast<std::size_t>(index)], strength, s.doc.params);
  changed(s);
  commit(s);
}

void randomShape(EditorState& s, std::uint64_t seed) {
  // alpha ~ N(0, I): the shape basis is scaled by its standard deviations (PCA, issue 4).
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n(0.0, 1.0);
  s.doc.params.alpha = Eigen::VectorXd::Zero(kModelShapeComponents);
  for (int i = 0; i < kModelShapeComponents; ++i) s.doc.params.alpha[i] = std::clamp(n(rng), -3.0, 3.0);
  changed(s);
  commit(s);
}

void frameAll(EditorState& s) {
  if (s.V.rows() == 0) return;
  const Eigen::RowVector3d lo = s.V.colwise().minCoeff(), hi = s.V.colwise().maxCoeff();
  s.camera.frame({lo.x(), lo.y(), lo.z()}, {hi.x(), hi.y(), hi.z()},
                 static_cast<double>(s.viewport_w) / std::max(1, s.viewport_h));
}

void exportMesh(const EditorState& s, const std::string& path) {
  if (!s.model) throw Error(path + ": no model loaded, nothing to export");
  const std::string ext = std::filesystem::path(path).extension().string();
  if (ext == ".glb" || ext == ".obj" || ext == ".ply" || ext == ".off" || ext == ".stl") {
    writeBody(path, TriMesh{s.V, s.model->faces}, s.dressing ? &*s.dressing : nullptr);
  } else {
    throw Error(path + ": export to .glb, .obj, .ply, .off or .stl");
  }
}

void exportMorphs(const EditorState& s, const std::string& path,
                  const std::vector<std::string>& components,
                  const std::vector<std::string>& poseFiles) {
  if (!s.model) throw Error(path + ": no model loaded, nothing to export");
  if (std::filesystem::path(path).extension() != ".glb")
    throw Error(path + ": morph targets are exported to .glb");
  if (components.empty() && poseFiles.empty())
    throw Error(path + ": choose components or pose files for the morph targets");
  // Parse everything first: nothing is evaluated or written for a bad entry.
  std::vector<ComponentRef> comps;
  for (const std::string& c : components) comps.push_back(parseComponent(c, *s.model));
  std::vector<std::pair<std::string, ModelParams>> poses;
  for (const std::string& f : poseFiles)
    poses.emplace_back(std::filesystem::path(f).stem().string(),
                       loadSession(f, *s.model).doc.params);
  ModelEvaluator ev(*s.model);
  ModelParams rest = neutralParams(*s.model);
  rest.alpha = s.doc.params.alpha;
  const Points base = ev.evaluate(rest);
  GlbOptions options;
  for (const ComponentRef& c : comps) {
    ModelParams p = rest;
    p.beta[c.kind][c.group][c.index] = 1.0;
    options.morphTargets.emplace_back(componentName(c), ev.evaluate(p));
  }
  for (auto& [name, p] : poses) {
    p.alpha = rest.alpha;  // the targets are poses of the exported person
    options.morphTargets.emplace_back(name, ev.evaluate(p));
  }
  writeBody(path, TriMesh{base, s.model->faces}, s.dressing ? &*s.dressing : nullptr, options);
}

void saveSessionFile(const EditorState& s, const std::string& path) {
  if (!s.model) throw Error(path + ": no model loaded, nothing to save");
  SessionFile f;
  f.doc = s.doc;
  f.camera = s.camera;
  f.keyframes = s.timeline.keyframes;
  saveSession(path, f, *s.model);
}

void loadSessionFile(EditorState& s, const std::string& path) {
  if (!s.model) throw Error(path + ": no model loaded");
  SessionFile f = loadSession(path, *s.model);
  s.doc = std::move(f.doc);
  if (f.camera) s.camera = *f.camera;
  if (!f.keyframes.empty() || !s.timeline.keyframes.empty()) {
    s.timeline.keyframes = std::move(f.keyframes);
    s.timeline.selectedKeyframe = -1;
    ++s.timeline.keyframesVersion;
  }
  s.activeHandle = -1;
  s.refineNext = true;
  changed(s);
  commit(s);
}

std::string defaultAutosavePath() {
  if (const char* p = std::getenv("PANOMAN_AUTOSAVE")) return p;
  if (const char* x = std::getenv("XDG_STATE_HOME"); x && *x)
    return (std::filesystem::path(x) / "panoman" / "autosave.json").string();
  if (const char* h = std::getenv("HOME"); h && *h)
    return (std::filesystem::path(h) / ".local" / "state" / "panoman" / "autosave.json").string();
  return {};
}

bool autosaveIfDue(EditorState& s, double now_s) {
  if (s.autosavePath.empty() || !s.model || s.restoreOffer) return false;
  if (now_s - s.lastAutosave_s < s.autosaveInterval_s) return false;
  if (s.autosavedDoc && *s.autosavedDoc == s.doc) return false;
  if (!s.autosavedDoc && s.doc == neutralDoc(*s.model)) return false;  // nothing to lose yet
  s.lastAutosave_s = now_s;
  try {
    std::filesystem::create_directories(std::filesystem::path(s.autosavePath).parent_path());
    saveSessionFile(s, s.autosavePath);
    s.autosavedDoc = s.doc;
    return true;
  } catch (const std::exception& e) {
    s.status = std::string("autosave failed: ") + e.what();
    return false;
  }
}

void removeAutosave(const EditorState& s) {
  if (s.autosavePath.empty() || s.restoreOffer) return;  // an unanswered offer stays on disk
  std::error_code ec;
  std::filesystem::remove(s.autosavePath, ec);
}

void findAutosave(EditorState& s) {
  s.restoreOffer.reset();
  if (s.autosavePath.empty() || !s.model || !std::filesystem::exists(s.autosavePath)) return;
  try {
    s.restoreOffer = loadSession(s.autosavePath, *s.model);
  } catch (const std::exception& e) {
    s.status = std::string("an autosaved session was found but not restored: ") + e.what();
  }
}

void acceptRestore(EditorState& s, bool restore) {
  if (!s.restoreOffer) return;
  SessionFile f = std::move(*s.restoreOffer);
  s.restoreOffer.reset();
  if (restore) {
    s.doc = std::move(f.doc);
    if (f.camera) s.camera = *f.camera;
    s.activeHandle = -1;
    s.status = "restored the autosaved session";
    commit(s);
  } else {
    std::error_code ec;
    std::filesystem::remove(s.autosavePath, ec);
  }
}

void updateColours(EditorState& s) {
  if (!s.model) return;
  std::optional<ComponentRef> want = s.hovered;
  if (!want && s.inspectorOn) want = s.inspected;
  if (want == s.coloured) return;
  s.coloured = want;
  if (!want) return;
  s.coloursMap = componentMap(*s.model, *want);
  s.colours = colourMap(s.coloursMap.vertexMagnitude, 0.0,
                        s.coloursMap.scaleTop > 0 ? s.coloursMap.scaleTop : 1.0);
  // Outside the support the body keeps its own colour, so the support stands out.
  for (Eigen::Index v = 0; v < s.colours.rows(); ++v)
    if (s.coloursMap.vertexMagnitude[v] == 0) s.colours.row(v) << kBodyColour[0], kBodyColour[1], kBodyColour[2];
  s.coloursDirty = true;
}

}  // namespace panoman::editor
