#include "app/editor/clip_player.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <mutex>
#include <optional>
#include <thread>
#include <utility>

#include "app/editor/mesh_worker.h"
#include "core/base/error.h"
#include "core/geometry/topology.h"
#include "core/io/bvh.h"
#include "core/io/template_mesh.h"
#include "core/rig/fold_free.h"
#include "core/rig/skinning.h"
#include "core/solve/animation.h"
#include "core/solve/frame_poser.h"

namespace panoman::editor {

namespace {

using Clock = std::chrono::steady_clock;

double secondsSince(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

/// animate's default --tolerance-mm: vertices a frame moves by less are left out of its target.
constexpr double kSparseTolerance_m = 1e-4;
/// Frames toned at once (see runClip).
constexpr int kToningChunk = 24;

struct Job {
  ClipStatus::Source source = ClipStatus::Source::None;
  std::uint64_t generation = 0;
  // A clip.
  std::shared_ptr<const BvhMotion> motion;
  std::string path;
  ClipOptions options;
  Eigen::VectorXd alpha;
  // Documents.
  std::vector<EditorDoc> docs;
  double fps = 0;
};

}  // namespace

struct ClipPlayer::Impl {
  const PanoManModel& model;
  std::function<void()> notify;

  mutable std::mutex m;
  mutable std::condition_variable wake, changed;
  bool stop = false;
  std::uint64_t lastGeneration = 0;
  std::optional<Job> pending;
  std::optional<Job> lastClip;  // what setAlpha restarts
  // What the frames are, under m.
  ClipStatus status;
  std::vector<std::shared_ptr<const Points>> frames;
  std::shared_ptr<const Clip> clip;
  Points rest;
  Eigen::Vector3d pivot = Eigen::Vector3d::Zero();

  mutable std::mutex rigMutex;
  mutable std::shared_ptr<const TemplateRig> rig;

  std::thread thread;

  Impl(const PanoManModel& model_, std::function<void()> notify_)
      : model(model_), notify(std::move(notify_)) {}

  std::shared_ptr<const TemplateRig> templateRig() const {
    const std::lock_guard<std::mutex> lock(rigMutex);
    if (!rig) {
      TemplateRig r = buildTemplateRig(kTemplatePath, defaultAssetsDir());
      if (r.mesh.V.rows() != model.numVertices() || r.skeleton.names != model.jointNames)
        throw Error(
            "the model is not on the template's mesh and skeleton: clips and the rigged avatar "
            "need the template's rig");
      rig = std::make_shared<const TemplateRig>(std::move(r));
    }
    return rig;
  }

  void submit(Job job) {
    {
      const std::lock_guard<std::mutex> lock(m);
      job.generation = ++lastGeneration;
      status = ClipStatus{};
      status.source = job.source;
      status.generation = job.generation;
      status.name = job.source == ClipStatus::Source::Clip ? job.path : "keyframes";
      status.fps = job.source == ClipStatus::Source::Clip ? job.options.fps : job.fps;
      status.busy = true;
      frames.clear();
      clip.reset();
      if (job.source == ClipStatus::Source::Clip)
        lastClip = job;
      else
        lastClip.reset();
      pending = std::move(job);
    }
    wake.notify_one();
    changed.notify_all();
  }

  bool cancelled(std::uint64_t generation) const {
    const std::lock_guard<std::mutex> lock(m);
    return stop || pending.has_value() || status.generation != generation;
  }

  /// Makes the frames of `generation` `n` empty slots, with the clip the export needs.
  bool start(std::uint64_t generation, int n, std::shared_ptr<const Clip> c, Points r,
             const Eigen::Vector3d& p, double prepare_s) {
    const std::lock_guard<std::mutex> lock(m);
    if (status.generation != generation) return false;
    status.total = n;
    status.prepare_s = prepare_s;
    frames.assign(static_cast<std::size_t>(n), nullptr);
    clip = std::move(c);
    rest = std::move(r);
    pivot = p;
    return true;
  }

  void publish(std::uint64_t generation, int k, Points mesh, Clock::time_point t0) {
    {
      const std::lock_guard<std::mutex> lock(m);
      if (status.generation != generation) return;
      frames[static_cast<std::size_t>(k)] = std::make_shared<const Points>(std::move(mesh));
      ++status.done;
      status.framesPerSecond = status.done / std::max(1e-9, secondsSince(t0));
    }
    changed.notify_all();
    if (notify) notify();
  }

  void runClip(const Job& job) {
    const auto t0 = Clock::now();
    const std::shared_ptr<const TemplateRig> r = templateRig();
    Points restShape = modelRestShape(model, job.alpha);
    const Joints joints{model.jointNames, model.jointParents, model.jointRegressor * restShape};
    auto c = std::make_shared<Clip>(retargetClip(*job.motion, joints, job.path, job.options));
    if (cancelled(job.generation)) return;
    const Topology topo(model.faces, model.numVertices(), job.path);
    const SkinningRig identityRig = rigForIdentity(*r, restShape, joints.rest);
    if (cancelled(job.generation)) return;
    const FramePoser poser = makeFramePoser(model, job.alpha, *r);
    if (cancelled(job.generation)) return;
    const int n = static_cast<int>(c->poses.size());
    const Eigen::RowVector3d root = joints.rest.row(0);
    if (!start(job.generation, n, c, restShape, root.transpose(), secondsSince(t0))) return;
    // Toned where the rig's skinning folds, as animate does unless --raw-retarget, a chunk of
    // frames at a time so that the first frames show early and a cancel is noticed between
    // chunks. Each chunk is toned with `window` frames more on either side: a frame's tone
    // depends only on the frames within the window, so the kept frames are toned exactly as a
    // call on the whole clip tones them.
    const std::vector<SkeletonPose> raw = c->poses;
    FoldFreeOptions toning;
    toning.cancelled = [&] { return cancelled(job.generation); };
    const int window = toning.window;
    const auto t1 = Clock::now();
    for (int a = 0; a < n; a += kToningChunk) {
      const int b = std::min(n, a + kToningChunk);
      const int lo = std::max(0, a - window), hi = std::min(n, b + window);
      std::vector<SkeletonPose> part(raw.begin() + lo, raw.begin() + hi);
      if (makeFoldFree(part, topo, restShape, identityRig, toning).cancelled) return;
      for (int k = a; k < b; ++k)
        c->poses[static_cast<std::size_t>(k)] = part[static_cast<std::size_t>(k - lo)];
      for (int k = a; k < b; ++k) {
        if (cancelled(job.generation)) return;
        Points mesh = poser(c->poses[static_cast<std::size_t>(k)]);
        // The root joint where it is at rest: the root's motion is the glTF node's (animate).
        const Points J = model.jointRegressor * mesh;
        mesh.rowwise() += root - J.row(0);
        publish(job.generation, k, std::move(mesh), t1);
      }
    }
  }

  void runDocuments(const Job& job) {
    const auto t0 = Clock::now();
    const auto n = static_cast<int>(job.docs.size());
    auto c = std::make_shared<Clip>();
    c->fps = job.fps;
    for (int k = 0; k < n; ++k) c->sourceFrame.push_back(k);
    c->poses.resize(job.docs.size());
    c->rootRotation.assign(job.docs.size(), Eigen::Matrix3d::Identity());
    c->rootTravel = Points::Zero(n, 3);
    if (!start(job.generation, n, c, modelRestShape(model, job.docs.front().params.alpha),
               Eigen::Vector3d::Zero(), secondsSince(t0)))
      return;
    MeshWorker worker(model);
    // Keyframes posed by joints are posed as the editor poses them: by the template rig.
    if (std::any_of(job.docs.begin(), job.docs.end(),
                    [](const EditorDoc& d) { return !d.jointsDeg.empty(); }))
      worker.setRig(templateRig());
    const auto t1 = Clock::now();
    for (int k = 0; k < n; ++k) {
      MeshRequest request;
      request.doc = job.docs[static_cast<std::size_t>(k)];
      request.refine = true;  // to full tolerance: these frames are the animation's
      worker.submit(std::move(request));
      while (!worker.waitIdle(0.05))
        if (cancelled(job.generation)) return;
      std::optional<MeshResult> last;
      while (std::optional<MeshResult> r = worker.take()) last = std::move(r);
      if (!last || last->V.rows() != model.numVertices())
        throw Error("keyframes: frame " + std::to_string(k) + " did not evaluate");
      publish(job.generation, k, std::move(last->V), t1);
    }
  }

  void loop() {
    for (;;) {
      Job job;
      {
        std::unique_lock<std::mutex> lock(m);
        wake.wait(lock, [this] { return stop || pending.has_value(); });
        if (stop) return;
        job = std::move(*pending);
        pending.reset();
      }
      std::string error;
      try {
        if (job.source == ClipStatus::Source::Clip)
          runClip(job);
        else
          runDocuments(job);
      } catch (const std::exception& e) {
        error = e.what();
      }
      {
        const std::lock_guard<std::mutex> lock(m);
        if (status.generation == job.generation && !pending) {
          status.busy = false;
          status.error = error;
        }
      }
      changed.notify_all();
      if (notify) notify();
    }
  }
};

ClipPlayer::ClipPlayer(const PanoManModel& model, std::function<void()> notify)
    : impl_(std::make_unique<Impl>(model, std::move(notify))) {
  impl_->thread = std::thread([this] { impl_->loop(); });
}

ClipPlayer::~ClipPlayer() {
  {
    const std::lock_guard<std::mutex> lock(impl_->m);
    impl_->stop = true;
  }
  impl_->wake.notify_one();
  impl_->thread.join();
}

void ClipPlayer::loadClip(const ClipRequest& request, const Eigen::VectorXd& alpha) {
  if (!std::isfinite(request.fps) || request.fps <= 0 || request.fps > 1000)
    throw Error(request.path + ": the fps must be in (0, 1000]");
  Job job;
  job.source = ClipStatus::Source::Clip;
  job.path = request.path;
  BvhReadOptions bo;
  bo.keepRowsBeyondFrameCount = true;  // as animate reads clips
  job.motion = std::make_shared<const BvhMotion>(readBvh(request.path, bo));
  if (!request.frames.empty())
    parseFrameRange(request.frames, request.path + ": frames", job.options);
  job.options.fps = request.fps;
  job.alpha = alpha;
  // Retargeted now once, so that a clip the retargeting cannot map, or a frame range outside it,
  // is reported at once (a few milliseconds: no posing).
  const PanoManModel& model = impl_->model;
  const Points rest = modelRestShape(model, alpha);
  const Joints joints{model.jointNames, model.jointParents, model.jointRegressor * rest};
  retargetClip(*job.motion, joints, request.path, job.options);
  impl_->submit(std::move(job));
}

void ClipPlayer::loadDocuments(std::vector<EditorDoc> docs, double fps) {
  if (docs.empty()) throw Error("keyframes: nothing to compute");
  if (!std::isfinite(fps) || fps <= 0) throw Error("keyframes: the fps must be positive");
  Job job;
  job.source = ClipStatus::Source::Documents;
  job.docs = std::move(docs);
  job.fps = fps;
  impl_->submit(std::move(job));
}

void ClipPlayer::setAlpha(const Eigen::VectorXd& alpha) {
  std::optional<Job> job;
  {
    const std::lock_guard<std::mutex> lock(impl_->m);
    if (!impl_->lastClip) return;
    const Eigen::VectorXd& a = impl_->lastClip->alpha;
    if (a.size() == alpha.size() && a == alpha) return;
    job = impl_->lastClip;
  }
  job->alpha = alpha;
  impl_->submit(std::move(*job));
}

Eigen::VectorXd ClipPlayer::alpha() const {
  const std::lock_guard<std::mutex> lock(impl_->m);
  return impl_->lastClip ? impl_->lastClip->alpha : Eigen::VectorXd();
}

ClipStatus ClipPlayer::status() const {
  const std::lock_guard<std::mutex> lock(impl_->m);
  return impl_->status;
}

std::shared_ptr<const Points> ClipPlayer::frame(int k) const {
  const std::lock_guard<std::mutex> lock(impl_->m);
  if (k < 0 || static_cast<std::size_t>(k) >= impl_->frames.size()) return nullptr;
  return impl_->frames[static_cast<std::size_t>(k)];
}

int ClipPlayer::nearestComputed(int k) const {
  const std::lock_guard<std::mutex> lock(impl_->m);
  const auto n = static_cast<int>(impl_->frames.size());
  for (int d = 0; d < n; ++d) {
    for (int j : {k - d, k + d})
      if (j >= 0 && j < n && impl_->frames[static_cast<std::size_t>(j)]) return j;
    if (k - d < 0 && k + d >= n) break;
  }
  return -1;
}

bool ClipPlayer::waitDone(double timeout_s) const {
  std::unique_lock<std::mutex> lock(impl_->m);
  return impl_->changed.wait_for(lock, std::chrono::duration<double>(timeout_s),
                                 [this] { return !impl_->status.busy; });
}

GlbOptions ClipPlayer::animation(const std::string& path, Points& rest,
                                 const BodyDressing* dressing) const {
  std::vector<Points> frames;
  std::shared_ptr<const Clip> clip;
  Eigen::Vector3d pivot;
  {
    const std::lock_guard<std::mutex> lock(impl_->m);
    const ClipStatus& st = impl_->status;
    if (st.source == ClipStatus::Source::None)
      throw Error(path + ": no clip or keyframes on the timeline to export");
    if (st.total == 0 || st.done < st.total)
      throw Error(path + ": " + std::to_string(st.done) + " of " + std::to_string(st.total) +
                  " frames computed; export once they all are");
    for (const auto& f : impl_->frames) frames.push_back(*f);
    clip = impl_->clip;
    rest = impl_->rest;
    pivot = impl_->pivot;
  }
  return animationGlb(rest, frames, *clip, pivot, kSparseTolerance_m, dressing);
}

std::shared_ptr<const TemplateRig> ClipPlayer::rig() const { return impl_->templateRig(); }

}  // namespace panoman::editor
