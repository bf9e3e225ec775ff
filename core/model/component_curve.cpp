#include "core/model/component_curve.h"

#include <algorithm>
#include <chrono>
#include <memory>
#include <mutex>

#include "core/base/error.h"
#include "core/base/parallel.h"
#include "core/geometry/reconstruct.h"
#include "core/model/model.h"
#include "core/model/model_eval.h"
#include "core/model/sploc.h"
#include "core/model/train.h"

namespace panoman {

namespace {

using Clock = std::chrono::steady_clock;
using Eigen::Index;
using Eigen::MatrixXd;

/// The group's last 10 % (rounded, at least 2) are held out.
int heldOutCount(int samples) { return std::max(2, (samples + 5) / 10); }

/// Frames decomposed: the training part, thinned to at most maxFrames.
int framesUsed(int samples, int maxFrames) {
  return std::min(maxFrames, samples - heldOutCount(samples));
}

/// g for the worker threads: an item borrows one and gives it back, so at most one per thread is
/// built, and each keeps its topology factorisations from sample to sample (setRest).
class ReconstructorPool {
 public:
  explicit ReconstructorPool(const Topology& topo) : topo_(topo) {}

  std::unique_ptr<Reconstructor> take(const Points& rest, const std::string& what) {
    std::unique_ptr<Reconstructor> g;
    {
      const std::lock_guard<std::mutex> lock(mutex_);
      if (!free_.empty()) {
        g = std::move(free_.back());
        free_.pop_back();
      }
    }
    if (g)
      g->setRest(rest, what);
    else
      g = std::make_unique<Reconstructor>(topo_, rest, ReconstructorOptions{}, what);
    return g;
  }

  void give(std::unique_ptr<Reconstructor> g) {
    const std::lock_guard<std::mutex> lock(mutex_);
    free_.push_back(std::move(g));
  }

 private:
  const Topology& topo_;
  std::mutex mutex_;
  std::vector<std::unique_ptr<Reconstructor>> free_;
};

}  // namespace

void checkComponentCurve(const Dataset& data, int group, const std::vector<int>& counts,
                         const CurveOptions& o) {
  if (group < 0 || group >= kModelGroups)
    throw Error(data.dir + ": no group " + std::to_string(group) + " (body, face or hand)");
  const DatasetSubset& s = data.subsets[static_cast<std::size_t>(group)];
  const std::string where = data.dir + "/" + s.name;
  if (o.maxFrames < 1 || o.iterations < 0 || o.threads < 1)
    throw Error(where + ": component curve options out of range (frames " +
                std::to_string(o.maxFrames) + " must be >= 1, iterations " +
                std::to_string(o.iterations) + " >= 0, threads " + std::to_string(o.threads) +
                " >= 1)");
  if (s.samples < 3)
    throw Error(where + ": " + std::to_string(s.samples) +
                " samples are too few for a component curve (2 are held out, 1 is decomposed)");
  if (counts.empty()) throw Error(where + ": no component counts given");
  for (std::size_t i = 0; i < counts.size(); ++i) {
    if (counts[i] < 1)
      throw Error(where + ": component count " + std::to_string(counts[i]) + " is not positive");
    if (i > 0 && counts[i] <= counts[i - 1])
      throw Error(where + ": component counts must increase, " + std::to_string(counts[i - 1]) +
                  " is followed by " + std::to_string(counts[i]));
  }
  const int frames = framesUsed(s.samples, o.maxFrames);
  if (counts.back() > frames)
    throw Error(where + ": " + std::to_string(counts.back()) + " components are more than the " +
                std::to_string(frames) + " frames decomposed (" + std::to_string(s.samples) +
                " samples, the last " + std::to_string(heldOutCount(s.samples)) +
                " held out, at most " + std::to_string(o.maxFrames) +
                " frames); ask for fewer components or more frames");
}

ComponentCurve componentCurve(const Dataset& data, const Topology& topo, const Points& templateV,
                              int group, const std::vector<int>& counts, const CurveOptions& o) {
  const auto start = Clock::now();
  checkComponentCurve(data, group, counts, o);
  if (templateV.rows() != topo.numVertices() || data.numVertices != topo.numVertices())
    throw Error(data.dir + ": the dataset, template and topology differ in vertex count");
  const DatasetSubset& s = data.subsets[static_cast<std::size_t>(group)];
  const int nv = topo.numVertices();
  const int heldOut = heldOutCount(s.samples), train = s.samples - heldOut;

  // RL / RA of the decomposed frames (top rows) and of the held-out samples (bottom rows).
  std::vector<int> rows = evenlySpaced(train, o.maxFrames);
  const auto F = static_cast<Index>(rows.size());
  for (int i = train; i < s.samples; ++i) rows.push_back(i);
  MatrixXd X[kModelKinds], H[kModelKinds];
  {
    MatrixXd all[kModelKinds];
    subsetRla(s, topo, rows, o.threads, o.progress, all[kKindRl], all[kKindRa]);
    for (int k = 0; k < kModelKinds; ++k) {
      X[k] = all[k].topRows(F);
      H[k] = all[k].bottomRows(heldOut);
    }
  }

  ComponentCurve curve;
  curve.group = s.name;
  curve.samples = s.samples;
  curve.heldOut = heldOut;
  curve.frames = static_cast<int>(F);
  const EdgeGeodesicDistance distance(topo, templateV);
  TrainOptions settings;
  settings.splocIterations = o.iterations;
  settings.threads = o.threads;
  ReconstructorPool pool(topo);
  for (const int K : counts) {
    const auto t = Clock::now();
    CurvePoint p;
    p.components = K;
    MatrixXd fitted[kModelKinds];  // held-out RL / RA as the K components give them
    std::int64_t nonzeros = 0;
    for (int k = 0; k < kModelKinds; ++k) {
      const std::string stage = s.name + " " + kModelKindNames[k] + " K=" + std::to_string(K);
      SplocOptions so = groupSplocOptions(settings, group);
      so.components = K;
      if (o.progress) {
        so.progress = [&](int it, double) { o.progress(stage, it + 1, o.iterations); };
        o.progress(stage, 0, o.iterations);
      }
      const SplocResult r = computeSplocs(X[k], distance, so);
      nonzeros += r.components.nonZeros();
      fitted[k] = splocWeights(r.components, H[k]) * r.components.transpose();
      const double norm = H[k].norm();
      (k == kKindRl ? p.rlRelativeResidual : p.raRelativeResidual) =
          norm > 0 ? (H[k] - fitted[k]).norm() / norm : 0.0;
    }
    p.nonzerosPerComponent = static_cast<double>(nonzeros) / (2.0 * K);

    std::vector<AlignedError> errors(static_cast<std::size_t>(heldOut));
    parallelFor(heldOut, o.threads, s.name + " g K=" + std::to_string(K), o.progress, [&](int i) {
      const int row = train + i;
      const std::string what = data.dir + "/" + s.name + " sample " + std::to_string(row);
      std::unique_ptr<Reconstructor> g = pool.take(s.restOf(row, nv), what + " rest shape");
      const Points V =
          g->reconstruct(fitted[kKindRl].row(i).transpose(), fitted[kKindRa].row(i).transpose());
      pool.give(std::move(g));
      errors[static_cast<std::size_t>(i)] = rigidAlignedError(V, s.sample(row, nv));
    });
    for (const AlignedError& e : errors) {
      p.vertexMeanMm += 1e3 * e.mean / heldOut;
      p.vertexMaxMm = std::max(p.vertexMaxMm, 1e3 * e.max);
    }
    p.seconds = std::chrono::duration<double>(Clock::now() - t).count();
    curve.points.push_back(p);
  }
  curve.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  return curve;
}

}  // namespace panoman
