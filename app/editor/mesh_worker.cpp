#include "app/editor/mesh_worker.h"

#include <chrono>
#include <cmath>

#include "core/base/error.h"
#include "core/geometry/mesh_measure.h"
#include "core/geometry/vertex_normals.h"
#include "core/model/theta_mlp.h"
#include "core/solve/fit.h"
#include "core/solve/joint_pose.h"

namespace panoman::editor {

namespace {
double msSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}
bool allFinite(const Points& V) { return V.allFinite(); }
}  // namespace

struct MeshWorker::Impl {
  const PanoManModel& model;
  std::function<void()> notify;
  double budget_ms;
  int maxUpdates;

  mutable std::mutex mutex;
  std::condition_variable wake, done;
  std::optional<MeshRequest> pending;
  std::optional<MeshResult> result;
  std::uint64_t nextId = 1, submitted = 0, finished = 0;
  bool stop = false;

  // Worker-thread state.
  ModelEvaluator evaluator, draftEvaluator;
  std::optional<ModelParams> evaluatedParams;
  bool evaluatedDraft = false;
  ModelEvaluator* lastEvaluator = nullptr;  // the one that evaluated evaluatedParams
  Points guidance;  // g(alpha, beta) of evaluatedParams
  Points rest;      // B_S(alpha) of restAlpha
  std::optional<Eigen::VectorXd> restAlpha;
  Points lastGood;
  std::optional<DragSession> session;
  std::vector<int> sessionPins;
  std::vector<int> sessionVertices;
  // Posing by joints: the rig (set by the UI thread, under mutex), the poser, what it last posed.
  std::shared_ptr<const TemplateRig> rig;
  std::unique_ptr<JointPoser> poser;  // worker thread only (the wait predicate reads it there)
  bool poserFailed = false;
  std::optional<EditorDoc> posedDoc;  // alpha and joint angles of `guidance` when posed by joints
  bool posedRefined = false;
  Points posedJoints;
  std::thread thread;

  Impl(const PanoManModel& m, std::function<void()> n, double b, int u)
      : model(m),
        notify(std::move(n)),
        budget_ms(b),
        maxUpdates(u),
        evaluator(m, interactiveReconstructorOptions()),
        draftEvaluator(m, draftReconstructorOptions()) {
    thread = std::thread([this] { run(); });
  }

  void publish(MeshResult r) {
    if (r.V.rows() > 0 && r.N.rows() == 0) r.N = vertexNormals(r.V, model.faces);
    {
      std::lock_guard<std::mutex> lock(mutex);
      if (r.final) finished = r.id;
      result = std::move(r);
    }
    done.notify_all();
    if (notify) notify();
  }

  bool hasPending() {
    std::lock_guard<std::mutex> lock(mutex);
    return pending.has_value() || stop;
  }

  void run() {
    for (;;) {
      MeshRequest req;
      std::shared_ptr<const TemplateRig> prepare;
      {
        std::unique_lock<std::mutex> lock(mutex);
        wake.wait(lock, [this] {
          return stop || pending.has_value() || (rig && !poser && !poserFailed);
        });
        if (stop) return;
        if (pending) {
          req = std::move(*pending);
          pending.reset();
        } else {
          prepare = rig;
        }
      }
      if (prepare) {
        // Idle with the rig just set: make the poser now (its fitters take a second or two on
        // the full model), not on the first joint dragged.
        try {
          poser = std::make_unique<JointPoser>(model, *prepare, Eigen::VectorXd());
        } catch (const std::exception&) {
          poserFailed = true;  // the first joint request reports why
        }
        continue;
      }
      try {
        process(req);
      } catch (const std::exception& e) {
        MeshResult r;
        r.id = req.id;
        r.final = true;
        r.V = lastGood;
        r.error = e.what();
        session.reset();
        posedDoc.reset();
        evaluatedParams.reset();
        lastEvaluator = nullptr;
        publish(std::move(r));
      }
    }
  }

  void processJoints(const MeshRequest& req) {
    MeshResult r;
    r.id = req.id;
    const bool same = posedDoc && posedDoc->jointsDeg == req.doc.jointsDeg &&
                      posedDoc->rootOffset_m == req.doc.rootOffset_m &&
                      posedDoc->params.alpha == req.doc.params.alpha &&
                      (posedRefined || !req.refine);
    if (!same) {
      if (!poser) {
        std::shared_ptr<const TemplateRig> rg;
        {
          std::lock_guard<std::mutex> lock(mutex);
          rg = rig;
        }
        if (!rg) throw Error("the skeleton is still loading; the joints apply once it has");
        poser = std::make_unique<JointPoser>(model, *rg, req.doc.params.alpha);
      }
      const auto t0 = std::chrono::steady_clock::now();
      posedDoc.reset();
      poser->setAlpha(req.doc.params.alpha);
      SkeletonPose pose = poseFromAngles(poser->joints(), poser->axes(), req.doc.jointsDeg);
      pose.rootTranslation = req.doc.rootOffset_m;
      JointPoseResult res;
      if (!req.refine && hasThetaMlp(model)) {
        // The draft as JointPoser makes it (theta -> beta MLP, g, placed on the joints), but g
        // by the worker's own draft evaluator: warm-started from the previous update and its
        // frame solve capped (header), as a dragged slider's.
        res.joints = panoman::posedJoints(poser->joints(), pose);
        thetaToBeta(model, req.doc.params.alpha, thetaOfPose(model, pose), res.params);
        res.V = placeOnJoints(model, draftEvaluator.evaluate(res.params), res.joints);
      } else {
        JointPoseOptions options;
        options.refine = true;
        res = poser->pose(pose, options);
      }
      if (!allFinite(res.V)) throw Error("posing by the joints gave a non-finite mesh");
      const double folded =
          invertedTriangleFraction(draftEvaluator.topology(), poser->rest(), res.V);
      if (folded > kFitMaxFolds)
        throw Error("this joint pose folds " +
                    std::to_string(static_cast<int>(
                        std::lround(folded * static_cast<double>(model.numFaces())))) +
                    " triangles of the mesh; kept the last good pose");
      guidance = res.V;
      posedJoints = res.joints;
      posedRefined = res.refined;
      posedDoc = req.doc;
      r.eval_ms = msSince(t0);
      // The beta path's cache no longer holds what is shown.
      evaluatedParams.reset();
      lastEvaluator = nullptr;
    }
    session.reset();
    r.V = guidance;
    r.joints = posedJoints;
    r.draft = !posedRefined;
    r.final = true;
    lastGood = r.V;
    publish(std::move(r));
  }

  void process(const MeshRequest& req) {
    if (!req.doc.jointsDeg.empty()) {
      processJoints(req);
      return;
    }
    posedDoc.reset();
    MeshResult r;
    r.id = req.id;
    const bool paramsChanged = !evaluatedParams || !sameParams(*evaluatedParams, req.doc.params) ||
                               (evaluatedDraft && req.refine);
    ModelEvaluator& ev = req.refine ? evaluator : draftEvaluator;
    if (paramsChanged) {
      const auto t0 = std::chrono::steady_clock::now();
      const Points& V = ev.evaluate(req.doc.params);
      if (!allFinite(V)) throw Error("the model gave a non-finite mesh for these parameters");
      if (!restAlpha || *restAlpha != req.doc.params.alpha) {
        rest = modelRestShape(model, req.doc.params.alpha);
        restAlpha = req.doc.params.alpha;
      }
      const double folded = invertedTriangleFraction(ev.topology(), rest, V);
      if (folded > kFitMaxFolds)
        throw Error("these parameters fold " + std::to_string(static_cast<int>(
                        std::lround(folded * static_cast<double>(model.numFaces())))) +
                    " triangles of the mesh; kept the last good pose");
      guidance = V;
      evaluatedParams = req.doc.params;
      evaluatedDraft = !req.refine;
      lastEvaluator = &ev;
      r.eval_ms = msSince(t0);
    }
    r.draft = evaluatedDraft;
    if (req.doc.handles.empty()) {
      session.reset();
      r.V = guidance;
      r.final = true;
      lastGood = r.V;
      publish(std::move(r));
      return;
    }
    std::vector<int> vertices;
    std::vector<DragHandle> moving;
    for (const EditorHandle& h : req.doc.handles) {
      vertices.push_back(h.vertex);
      moving.push_back({h.vertex, h.target});
    }
    if (paramsChanged || !session) {
      // New guidance: start again from g(alpha, beta), so the handles pull the new pose.
      session.emplace(lastEvaluator->topology(), rest, lastEvaluator->lastRl(),
                      lastEvaluator->lastRa(), guidance);
      sessionPins.clear();
      sessionVertices.clear();
    }
    if (vertices != sessionVertices || req.anchors != sessionPins) {
      session->setHandles(req.anchors, moving);
      sessionVertices = vertices;
      sessionPins = req.anchors;
    } else {
      for (std::size_t k = 0; k < moving.size(); ++k)
        if (session->moving()[k].target != moving[k].target)
          session->moveHandle(static_cast<int>(k), moving[k].target);
    }
    r.solved = true;
    for (int u = 0;; ++u) {
      const Points& V = session->update(budget_ms);
      if (!allFinite(V)) throw Error("the shell solver gave a non-finite mesh; kept the last good one");
      const DragStats& st = session->lastStats();
      MeshResult step;
      step.id = req.id;
      step.solved = true;
      step.V = V;
      step.eval_ms = u == 0 ? r.eval_ms : 0.0;
      step.solve_ms = st.ms;
      step.solverIterations = st.iterations;
      const bool last = st.converged || u + 1 >= maxUpdates || hasPending();
      if (last && req.refine && !hasPending()) {
        publish(std::move(step));
        const Points& R = session->refine();
        if (!allFinite(R)) throw Error("the refinement gave a non-finite mesh; kept the last good one");
        MeshResult fin;
        fin.id = req.id;
        fin.solved = true;
        fin.V = R;
        fin.solve_ms = session->lastStats().ms;
        fin.solverIterations = session->lastStats().iterations;
        fin.final = true;
        lastGood = fin.V;
        publish(std::move(fin));
        return;
      }
      step.final = last;
      lastGood = step.V;
      publish(std::move(step));
      if (last) return;
    }
  }
};

MeshWorker::MeshWorker(const PanoManModel& model, std::function<void()> notify,
                       double stepBudget_ms, int maxUpdates)
    : impl_(std::make_unique<Impl>(model, std::move(notify), stepBudget_ms, maxUpdates)) {}

MeshWorker::~MeshWorker() {
  {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    impl_->stop = true;
  }
  impl_->wake.notify_all();
  impl_->thread.join();
}

std::uint64_t MeshWorker::submit(MeshRequest request) {
  std::uint64_t id;
  {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    id = request.id = impl_->nextId++;
    impl_->submitted = id;
    impl_->pending = std::move(request);
  }
  impl_->wake.notify_all();
  return id;
}

std::optional<MeshResult> MeshWorker::take() {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  std::optional<MeshResult> r = std::move(impl_->result);
  impl_->result.reset();
  return r;
}

bool MeshWorker::idle() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->finished >= impl_->submitted;
}

void MeshWorker::setRig(std::shared_ptr<const TemplateRig> rig) {
  {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    impl_->rig = std::move(rig);
  }
  impl_->wake.notify_all();
}

bool MeshWorker::waitIdle(double timeout_s) {
  std::unique_lock<std::mutex> lock(impl_->mutex);
  return impl_->done.wait_for(lock, std::chrono::duration<double>(timeout_s),
                              [this] { return impl_->finished >= impl_->submitted; });
}

}  // namespace panoman::editor
