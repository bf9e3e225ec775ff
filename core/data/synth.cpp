#include "core/data/synth.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <mutex>
#include <nlohmann/json.hpp>
#include <numbers>
#include <thread>

#include "core/base/error.h"
#include "core/base/parallel.h"
#include "core/geometry/mesh_measure.h"
#include "core/geometry/rla.h"
#include "core/geometry/triangle_bvh.h"
#include "core/io/atomic_file.h"
#include "core/io/bvh.h"
#include "core/io/makehuman_assets.h"
#include "core/io/mesh_image.h"
#include "core/io/npy_file.h"
#include "core/model/shape_pca.h"
#include "core/rig/face_landmarks.h"
#include "core/rig/face_rig.h"
#include "core/rig/face_units.h"
#include "core/rig/mh_body.h"
#include "core/rig/plausible_pose.h"
#include "core/rig/pose_sampler.h"
#include "core/rig/retarget.h"

namespace panoman {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

struct Sizes {
  int identities, body, face, hand;  // counts of identities and of samples per subset
  int bodyIds, faceIds, handIds;     // identities used by each subset
  int mocapStride, sampledPoses;     // every k-th motion-capture frame; poses within limits
};

// Half the body samples take a sampled pose from a pool as large as the subset, so nearly every
// one is a pose of its own: the MLP correction generalises to new poses by their number (with 700
// pooled poses it improved held-out poses by 22-33 % over the components, with 3000 by 27-40 %;
// README, held-out evaluation).
Sizes sizesFor(bool quick) {
  if (quick) return {24, 40, 30, 30, 8, 6, 8, 300, 20};
  return {300, 3000, 2000, 2000, 150, 60, 120, 12, 3000};
}

/// An independent random stream for (purpose, index, attempt): results do not depend on the
/// order in which threads take work.
std::mt19937_64 streamRng(std::uint64_t seed, std::uint64_t purpose, std::uint64_t index,
                          std::uint64_t attempt = 0) {
  std::seed_seq seq{static_cast<std::uint32_t>(seed), static_cast<std::uint32_t>(seed >> 32),
                    static_cast<std::uint32_t>(purpose), static_cast<std::uint32_t>(index),
                    static_cast<std::uint32_t>(attempt)};
  return std::mt19937_64(seq);
}

struct Quality {
  bool finite = true;
  double inverted = 0, minRatio = 1, maxRatio = 1;
  bool ok() const { return finite && inverted <= 1e-3 && minRatio >= 0.5 && maxRatio <= 2.0; }
};

/// Draws that fail the checks are redrawn; from the third on, also toned down, so every sample
/// ends with a pose the skin can take (at worst the rest).
double attenuation(int attempt) { return attempt < 3 ? 1.0 : std::pow(0.85, attempt - 2); }
constexpr int kMaxAttempts = 60;

/// Scale of the local variation on top of the macro bodies (1 = sampleIdentity's spread).
constexpr double kLocalVariation = 0.7;

Quality check(const Topology& topo, const Points& rest, const Points& V) {
  Quality q;
  q.finite = V.allFinite();
  if (!q.finite) return q;
  q.inverted = invertedTriangleFraction(topo, rest, V);
  std::tie(q.minRatio, q.maxRatio) = edgeLengthRatioRange(topo, rest, V);
  return q;
}

void accumulate(SubsetQuality& s, const Quality& q) {
  s.finite &= q.finite;
  s.worstInvertedFraction = std::max(s.worstInvertedFraction, q.inverted);
  s.minEdgeRatio = std::min(s.minEdgeRatio, q.minRatio);
  s.maxEdgeRatio = std::max(s.maxEdgeRatio, q.maxRatio);
}

/// One subset being filled: vertices, labels and quality.
struct Subset {
  std::string name;
  int nv = 0, thetaCols = 0;
  std::vector<int> identityRows;  // global identity index of each row of the subset's rest.npy
  std::vector<float> vertices, theta;
  std::vector<std::int32_t> identity;
  std::vector<Quality> quality;
  std::vector<int> attempts;
  void resize(int n) {
    vertices.assign(static_cast<size_t>(n) * nv * 3, 0.f);
    theta.assign(static_cast<size_t>(n) * thetaCols, 0.f);
    identity.assign(n, 0);
    quality.assign(n, {});
    attempts.assign(n, 0);
  }
  void store(int i, const Points& V, const Eigen::MatrixXd& jointTheta,
             const std::vector<double>& expression) {
    float* out = vertices.data() + static_cast<size_t>(i) * nv * 3;
    for (Eigen::Index k = 0; k < V.size(); ++k) out[k] = static_cast<float>(V.data()[k]);
    float* t = theta.data() + static_cast<size_t>(i) * thetaCols;
    int c = 0;
    for (Eigen::Index j = 0; j < jointTheta.rows(); ++j)
      for (int a = 0; a < 3; ++a) t[c++] = static_cast<float>(jointTheta(j, a));
    for (double w : expression) t[c++] = static_cast<float>(w);
  }
};

Points rowOf(const std::vector<float>& data, int i, int nv) {
  Points V(nv, 3);
  const float* p = data.data() + static_cast<size_t>(i) * nv * 3;
  for (Eigen::Index k = 0; k < V.size(); ++k) V.data()[k] = p[k];
  return V;
}

void writeFloats(const std::string& path, const std::vector<float>& v,
                 std::vector<std::int64_t> shape) {
  NpyStreamWriter w(path, DType::Float32, 4, std::move(shape));
  w.append(v.data(), v.size() * sizeof(float));
  w.commit();
}

/// A grid of the first samples, all at one scale, framed on `focus` vertices (all if empty).
void writeContactSheet(const std::string& path, const Subset& s, const Triangles& F,
                       const std::vector<int>& focus, double yaw) {
  const int shown = std::min<int>(24, static_cast<int>(s.identity.size()));
  if (shown == 0) return;
  // The body sheet shares one frame, so sizes compare; face and hand tiles each frame their own
  // region, so an expression or gesture fills its tile.
  std::vector<Points> meshes;
  std::vector<Eigen::AlignedBox3d> boxes(shown);
  Eigen::AlignedBox3d shared;
  for (int i = 0; i < shown; ++i) {
    meshes.push_back(rowOf(s.vertices, i, s.nv));
    if (focus.empty()) {
      for (Eigen::Index v = 0; v < meshes.back().rows(); ++v)
        shared.extend(Eigen::Vector3d(meshes.back().row(v).transpose()));
    } else {
      for (int v : focus) boxes[i].extend(Eigen::Vector3d(meshes.back().row(v).transpose()));
    }
  }
  RenderView view;
  view.width = focus.empty() ? 128 : 192;
  view.height = focus.empty() ? 256 : 192;
  view.yaw_rad = yaw;
  std::vector<Image> tiles;
  for (int i = 0; i < shown; ++i) {
    view.frame = focus.empty() ? shared : boxes[i];
    tiles.push_back(renderMesh(meshes[i], F, view));
  }
  writePng(path, contactSheet(tiles, focus.empty() ? 12 : 8));
}

constexpr const char* kClips[] = {"01_01.bvh", "Boxing_Toes.bvh"};  // never 01_03.bvh

BvhReadOptions clipReadOptions() {
  BvhReadOptions ro;
  ro.keepRowsBeyondFrameCount = true;  // Boxing_Toes.bvh holds one row more than it declares
  return ro;
}

/// The face units a synthesis may show: per expression unit type and per pose unit, whether it
/// is held out (SynthOptions::holdOutUnits, with partners). Throws Error on an unknown name.
struct FaceUnitUse {
  std::vector<char> typeHeld, poseHeld;
};

FaceUnitUse faceUnitUse(const std::vector<std::string>& holdOut) {
  const auto& types = expressionUnitTypes();
  const auto& poses = facePoseUnitNames();
  FaceUnitUse u{std::vector<char>(types.size(), 0), std::vector<char>(poses.size(), 0)};
  for (const std::string& name : holdOut) {
    bool known = false;
    for (const std::string& n : {name, mirroredFaceUnitName(name)}) {
      for (std::size_t t = 0; t < types.size(); ++t)
        if (types[t] == n) u.typeHeld[t] = 1, known = true;
      for (std::size_t t = 0; t < poses.size(); ++t)
        if (poses[t] == n) u.poseHeld[t] = 1, known = true;
    }
    if (!known)
      throw Error("--hold-out-units: unknown unit '" + name +
                  "' (an expression unit type such as mouth-open or a face pose unit such as "
                  "JawDrop)");
  }
  return u;
}

void makeOutputFolder(const std::string& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir))
    throw Error(dir + ": cannot create the output folder (" +
                (ec ? ec.message() : std::string("a file is in the way")) + ")");
}

}  // namespace

void checkSynthInputs(const TemplateRig& rig, const SynthOptions& options) {
  faceUnitUse(options.holdOutUnits);
  if (!(options.faceRigShare >= 0 && options.faceRigShare <= 1))
    throw Error("--face-rig-share: give a share in [0, 1]");
  makeOutputFolder(options.outDir);
  for (const char* clip : kClips) {
    const std::string path = options.bvhDir + "/" + clip;
    const BvhMotion motion = readBvh(path, clipReadOptions());
    Retargeter(motion, rig.skin.joints, retargetMapFor(motion, path), path);
  }
}

SynthReport synthesiseDataset(const TemplateRig& rig, const SynthOptions& options) {
  const auto start = Clock::now();
  Sizes n = sizesFor(options.quick);
  if (options.faceOnly) {  // the face identities are the population's first: the same people
    n.identities = std::max(n.faceIds, 8);
    n.body = n.hand = 12;
    n.bodyIds = n.handIds = 8;
    n.sampledPoses = 20;
    n.mocapStride = 300;
  }
  const FaceUnitUse use = faceUnitUse(options.holdOutUnits);
  const int nv = static_cast<int>(rig.mesh.V.rows());
  const int nj = rig.skeleton.numJoints();
  const std::string assets = options.assetsDir.empty() ? defaultAssetsDir() : options.assetsDir;
  // Motion capture first: a missing or broken clip fails before minutes of work.
  makeOutputFolder(options.outDir);
  std::vector<SkeletonPose> poses;
  for (const char* clip : kClips) {
    const std::string path = options.bvhDir + "/" + clip;
    const BvhMotion motion = readBvh(path, clipReadOptions());
    const Retargeter retarget(motion, rig.skin.joints, retargetMapFor(motion, path), path);
    for (int f = 0; f < motion.frameCount(); f += n.mocapStride) poses.push_back(retarget.pose(f));
  }
  const int mocapPoses = static_cast<int>(poses.size());

  // Identities: MakeHuman's macro bodies as MakeHuman makes them (children to the old, every
  // gender, weight, muscle, height and ethnic mix), every second one with local variation of our
  // own on top (core/rig/mh_body.h). A macro body is never redrawn: its self-crossings are
  // MakeHuman's own (a 1-year-old's arms touch its body; the default human crosses itself more
  // than human.zae does), and rejecting them narrowed the population (no one under 9 years; ages
  // toned towards 25). Local variation that crosses the body more than its macro body does is
  // redrawn, from the third try on toned down.
  const MakeHumanAssets mh = loadMakeHumanAssets(assets + "/makehuman");
  const MhBodyMaker maker(mh, rig.mesh.V.col(1).minCoeff());
  std::vector<MhPerson> params(n.identities);
  std::vector<Points> rests(n.identities), joints(n.identities);
  const int templateCrossings =
      TriangleBvh(rig.mesh.V, rig.mesh.F).countSelfIntersections(rig.mesh.V, rig.topo.edges());
  std::vector<int> crossings(n.identities, 0);
  parallelFor(n.identities, options.threads, "identities", options.progress, [&](int i) {
    auto crossingsOf = [&](const Points& V) {
      return TriangleBvh(V, rig.mesh.F).countSelfIntersections(V, rig.topo.edges());
    };
    MhPerson person;
    {
      auto rng = streamRng(options.seed, 1, i);
      person.macro = sampleMhMacro(rng);
    }
    Points V = maker.personRest(person, rig.mesh.F, rig.skeleton, rig.skin.weights);
    const int macroCrossings = crossingsOf(V);
    int c = macroCrossings;
    for (int attempt = 0; i % 2 == 1; ++attempt) {
      auto rng = streamRng(options.seed, 6, i, attempt);
      MhPerson varied = person;
      varied.local = sampleMhLocalVariation(rng, kLocalVariation).scaled(attenuation(attempt));
      Points W = maker.personRest(varied, rig.mesh.F, rig.skeleton, rig.skin.weights);
      const int cw = crossingsOf(W);
      if (cw > macroCrossings && attempt < kMaxAttempts) continue;
      person = varied;
      V = std::move(W);
      c = cw;
      break;
    }
    params[i] = person;
    joints[i] = regressJoints(rig.skeleton, V);
    rests[i] = std::move(V);
    crossings[i] = std::max(0, c - templateCrossings);
  });
  const ShapePca pca = computeShapePca(rests, std::min(10, n.identities - 1));

  // Poses sampled within joint limits, on the template's skeleton frames.
  const std::vector<JointFrame> frames = anatomicalFrames(rig.skin.joints);
  for (int k = 0; k < n.sampledPoses; ++k) {
    auto rng = streamRng(options.seed, 2, k);
    poses.push_back(sampleBodyPose(rig.skin.joints, frames, rng));
  }

  const int maxRigs = std::max(n.bodyIds, n.handIds);
  std::vector<SkinningRig> rigs(maxRigs);
  std::vector<std::vector<JointFrame>> identityFrames(maxRigs);
  parallelFor(maxRigs, options.threads, "rigs", options.progress, [&](int i) {
    rigs[i] = rigForIdentity(rig, rests[i], joints[i]);
    identityFrames[i] = anatomicalFrames(rigs[i].joints);
  });

  const FaceLandmarks landmarks = readFaceLandmarks(assets + "/face_landmarks.json");
  std::vector<FaceRig> faceRigs(n.faceIds);
  parallelFor(n.faceIds, options.threads, "face rigs", options.progress,
              [&](int i) { faceRigs[i] = buildFaceRig(rests[i], rig.mesh.F, landmarks); });
  const std::vector<std::string>& rigExpressions = expressionNames();
  const int nr = static_cast<int>(rigExpressions.size());
  // The expression labels: the face rig's weights, then MakeHuman's units and pose units.
  std::vector<std::string> expressions = rigExpressions;
  for (const std::string& c : faceUnitColumnNames()) expressions.push_back(c);
  const int ne = static_cast<int>(expressions.size());

  // MakeHuman's face units, posed about each face identity's own bones: the heads of its macro
  // body's bones, moved with its head where local variation changed it.
  const FaceUnits units(mh);
  const std::vector<int> mirror = mirrorMap(rig.mesh.V);
  const double neckRestY = rig.skin.joints.rest(rig.skeleton.index("neck"), 1);
  std::vector<Points> faceHeads(n.faceIds);
  parallelFor(n.faceIds, options.threads, "face bones", options.progress, [&](int i) {
    const Points all = maker.macroVertices(params[i].macro);
    Eigen::RowVector3d shift = Eigen::RowVector3d::Zero();
    int count = 0;
    for (int v = 0; v < nv; ++v)
      if (rig.mesh.V(v, 1) > neckRestY) {
        shift += rests[i].row(v) - all.row(v);
        ++count;
      }
    Points heads = units.boneHeads(all);
    heads.rowwise() += shift / std::max(count, 1);
    faceHeads[i] = std::move(heads);
  });
  // Each unit alone at full strength first (the sculpts themselves, every set), then mixes.
  std::vector<FaceMix> singles;
  const int nt = static_cast<int>(expressionUnitTypes().size());
  const int np = static_cast<int>(facePoseUnitNames().size());
  for (int set = 0; set < static_cast<int>(expressionUnitSets().size()); ++set)
    for (int t = 0; t < nt; ++t)
      if (!use.typeHeld[static_cast<std::size_t>(t)]) {
        FaceMix m{set, Eigen::VectorXd::Zero(nt), Eigen::VectorXd::Zero(np), false};
        m.units[t] = 1.0;
        singles.push_back(m);
      }
  for (int p = 0; p < np; ++p)
    if (!use.poseHeld[static_cast<std::size_t>(p)]) {
      FaceMix m{0, Eigen::VectorXd::Zero(nt), Eigen::VectorXd::Zero(np), false};
      m.poseUnits[p] = 1.0;
      singles.push_back(m);
    }
  std::vector<int> freeTypes, freePoses;
  for (int t = 0; t < nt; ++t)
    if (!use.typeHeld[static_cast<std::size_t>(t)]) freeTypes.push_back(t);
  for (int p = 0; p < np; ++p)
    if (!use.poseHeld[static_cast<std::size_t>(p)]) freePoses.push_back(p);
  const int singleSamples = std::min<int>(static_cast<int>(singles.size()), n.face / 2);

  auto makeSubset = [&](const std::string& name, int count, int ids) {
    Subset s;
    s.name = name;
    s.nv = nv;
    s.thetaCols = 3 * nj + ne;
    for (int i = 0; i < ids; ++i) s.identityRows.push_back(i);
    s.resize(count);
    return s;
  };

  // Posed samples: a random identity and one pose draw. A pose the identity's skin cannot take
  // (the checks above) is toned down only at the joints whose skin fails (makePlausible), so a
  // raised arm that stretches the armpit beyond 2 x does not also straighten the elbow or untwist
  // the forearm (with MakeHuman's sharp artist weights nearly every full pose fails somewhere;
  // toning the whole pose left a median elbow turn of 12 degrees).
  auto fillPosed = [&](Subset& s, int ids, std::uint64_t purpose, const auto& drawPose) {
    parallelFor(static_cast<int>(s.identity.size()), options.threads, s.name, options.progress,
                [&](int i) {
                  auto rng = streamRng(options.seed, purpose, i);
                  const int id = std::uniform_int_distribution<int>(0, ids - 1)(rng);
                  const SkeletonPose drawn = drawPose(rng, id);
                  const PlausiblePose p =
                      makePlausible(rig.topo, rests[id], rests[id], rigs[id], drawn);
                  const Quality q = check(rig.topo, rests[id], p.V);
                  s.store(i, p.V, poseToAxisAngle(p.pose), std::vector<double>(ne, 0.0));
                  s.identity[i] = id;
                  s.quality[i] = q;
                  s.attempts[i] = p.attempts;
                });
  };

  Subset body = makeSubset("body", n.body, n.bodyIds);
  fillPosed(body, n.bodyIds, 3, [&](std::mt19937_64& rng, int) {
    // Half motion capture, half poses within joint limits.
    const bool mocap = std::uniform_int_distribution<int>(0, 1)(rng) == 0;
    const int last = static_cast<int>(poses.size()) - 1;
    const int k = mocap ? std::uniform_int_distribution<int>(0, mocapPoses - 1)(rng)
                        : std::uniform_int_distribution<int>(mocapPoses, last)(rng);
    return poses[k];
  });

  Subset face = makeSubset("face", n.face, n.faceIds);
  auto faceDraw = [&](std::mt19937_64& rng, int sample, int id, double tone,
                      std::vector<double>& w) -> Points {
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    if (sample >= singleSamples && unit(rng) < options.faceRigShare) {
      // The synthetic rig: one to three of its expressions at random strengths.
      std::vector<double> r(static_cast<std::size_t>(nr), 0.0);
      const int k = std::uniform_int_distribution<int>(1, 3)(rng);
      for (int e = 0; e < k; ++e)
        r[static_cast<std::size_t>(std::uniform_int_distribution<int>(0, nr - 1)(rng))] =
            std::uniform_real_distribution<double>(0.3, 1.0)(rng) * tone;
      std::copy(r.begin(), r.end(), w.begin());
      return applyExpressions(faceRigs[id], rests[id], r);
    }
    FaceMix mix;
    if (sample < singleSamples) {
      mix = singles[static_cast<std::size_t>(sample)];
      mix.units *= tone;
      mix.poseUnits *= tone;
    } else {
      // As MakeHuman's expression mixer: a few units and / or pose units at random strengths,
      // mirrored half of the time (new data where a unit has no partner, or its partner differs).
      mix.set = std::uniform_int_distribution<int>(
          0, static_cast<int>(expressionUnitSets().size()) - 1)(rng);
      mix.units = Eigen::VectorXd::Zero(nt);
      mix.poseUnits = Eigen::VectorXd::Zero(np);
      const int kind = std::uniform_int_distribution<int>(0, 2)(rng);  // units, pose units, both
      std::uniform_real_distribution<double> strength(0.2, 1.0);
      if (kind != 1 && !freeTypes.empty()) {
        const int k = std::uniform_int_distribution<int>(1, 3)(rng);
        for (int e = 0; e < k; ++e)
          mix.units[freeTypes[std::uniform_int_distribution<std::size_t>(
              0, freeTypes.size() - 1)(rng)]] = strength(rng) * tone;
      }
      if (kind != 0 && !freePoses.empty()) {
        const int k = std::uniform_int_distribution<int>(1, 4)(rng);
        for (int e = 0; e < k; ++e)
          mix.poseUnits[freePoses[std::uniform_int_distribution<std::size_t>(
              0, freePoses.size() - 1)(rng)]] = strength(rng) * tone;
      }
      mix.mirrored = unit(rng) < 0.5;
    }
    const std::vector<double> c = mix.columns();
    std::copy(c.begin(), c.end(), w.begin() + nr);
    return units.apply(mix, rests[id], faceHeads[static_cast<std::size_t>(id)], mirror);
  };
  parallelFor(static_cast<int>(face.identity.size()), options.threads, face.name, options.progress,
              [&](int i) {
                for (int attempt = 0;; ++attempt) {
                  auto rng = streamRng(options.seed, 4, i, attempt);
                  const int id = std::uniform_int_distribution<int>(0, n.faceIds - 1)(rng);
                  std::vector<double> expression(static_cast<std::size_t>(ne), 0.0);
                  const Points V = faceDraw(rng, i, id, attenuation(attempt), expression);
                  const Quality q = check(rig.topo, rests[id], V);
                  if (!q.ok() && attempt < kMaxAttempts) continue;
                  face.store(i, V, Eigen::MatrixXd::Zero(nj, 3), expression);
                  face.identity[i] = id;
                  face.quality[i] = q;
                  face.attempts[i] = attempt;
                  return;
                }
              });

  Subset hand = makeSubset("hand", n.hand, n.handIds);
  fillPosed(hand, n.handIds, 5, [&](std::mt19937_64& rng, int id) {
    return sampleHandPose(rigs[id].joints, identityFrames[id], rng);
  });

  // Write everything; each file appears complete or not at all.
  SynthReport report;
  report.identities = n.identities;
  report.identitySelfIntersectionsMax = *std::max_element(crossings.begin(), crossings.end());
  for (Eigen::Index k = 0; k < pca.explainedVariance.size(); ++k)
    report.explainedVariance.push_back(pca.explainedVariance[k]);

  const std::string out = options.outDir;
  fs::create_directories(out + "/shape");
  {
    std::vector<float> all(static_cast<size_t>(n.identities) * nv * 3), p;
    for (int i = 0; i < n.identities; ++i) {
      for (Eigen::Index k = 0; k < rests[i].size(); ++k)
        all[static_cast<size_t>(i) * nv * 3 + k] = static_cast<float>(rests[i].data()[k]);
      const Eigen::VectorXd v = mhPersonVector(params[i]);
      for (Eigen::Index k = 0; k < v.size(); ++k) p.push_back(static_cast<float>(v[k]));
    }
    writeFloats(out + "/shape/rest.npy", all, {n.identities, nv, 3});
    writeFloats(out + "/shape/params.npy", p,
                {n.identities, static_cast<std::int64_t>(mhPersonParameterNames().size())});
    // The sliders span MakeHuman's macro bodies first; the local variation comes after them.
    std::vector<std::int32_t> macroOnly;
    for (int i = 0; i < n.identities; ++i)
      if (params[i].local.toVector().isZero()) macroOnly.push_back(i);
    NpyStreamWriter w(out + "/shape/slider_identities.npy", DType::Int32, 4,
                      {static_cast<std::int64_t>(macroOnly.size())});
    w.append(macroOnly.data(), macroOnly.size() * sizeof(std::int32_t));
    w.commit();
  }

  std::vector<std::string> thetaNames;
  for (const auto& jn : rig.skeleton.names)
    for (const char* a : {"x", "y", "z"}) thetaNames.push_back(jn + "." + a);
  for (const auto& e : expressions) thetaNames.push_back("expression." + e);

  nlohmann::json subsetsJson = nlohmann::json::object();
  for (Subset* s : {&body, &face, &hand}) {
    const std::string dir = out + "/" + s->name;
    fs::create_directories(dir);
    const int count = static_cast<int>(s->identity.size());
    writeFloats(dir + "/vertices.npy", s->vertices, {count, nv, 3});
    std::vector<float> rest;
    for (int id : s->identityRows)
      for (Eigen::Index k = 0; k < rests[id].size(); ++k)
        rest.push_back(static_cast<float>(rests[id].data()[k]));
    writeFloats(dir + "/rest.npy", rest,
                {static_cast<std::int64_t>(s->identityRows.size()), nv, 3});
    {
      NpyStreamWriter w(dir + "/identity.npy", DType::Int32, 4, {count});
      w.append(s->identity.data(), s->identity.size() * sizeof(std::int32_t));
      w.commit();
    }
    writeFloats(dir + "/theta.npy", s->theta, {count, s->thetaCols});

    SubsetQuality q;
    q.name = s->name;
    q.samples = count;
    q.identities = static_cast<int>(s->identityRows.size());
    for (int i = 0; i < count; ++i) {
      accumulate(q, s->quality[i]);
      q.rejected += s->attempts[i];
    }
    report.subsets.push_back(q);
    const nlohmann::json meta = {{"subset", s->name},
                                 {"samples", count},
                                 {"identities", q.identities},
                                 {"vertices", nv},
                                 {"theta_columns", thetaNames},
                                 {"quality",
                                  {{"rejected_draws", q.rejected},
                                   {"worst_inverted_fraction", q.worstInvertedFraction},
                                   {"min_edge_ratio", q.minEdgeRatio},
                                   {"max_edge_ratio", q.maxEdgeRatio},
                                   {"finite", q.finite}}}};
    writeFileAtomically(dir + "/meta.json", meta.dump(2) + "\n");
    subsetsJson[s->name] = meta["quality"];
    subsetsJson[s->name]["samples"] = count;
  }

  // Contact sheets: the whole body; the head for expressions; the left hand for gestures.
  std::vector<int> head, leftHand;
  const Eigen::RowVector3d wrist = rig.skin.joints.rest.row(rig.skeleton.index("wrist_l"));
  const double neckY = rig.skin.joints.rest(rig.skeleton.index("neck"), 1);
  for (int v = 0; v < nv; ++v) {
    if (rig.mesh.V(v, 1) > neckY + 0.06) head.push_back(v);
    if ((rig.mesh.V.row(v) - wrist).norm() < 0.22 && rig.mesh.V(v, 0) > wrist.x() - 0.02)
      leftHand.push_back(v);
  }
  writeContactSheet(out + "/body/contact_sheet.png", body, rig.mesh.F, {}, 0.0);
  writeContactSheet(out + "/face/contact_sheet.png", face, rig.mesh.F, head, 0.35);
  writeContactSheet(out + "/hand/contact_sheet.png", hand, rig.mesh.F, leftHand, -0.6);

  report.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  const nlohmann::json meta = {
      {"format", "panoman-dataset"},
      {"version", 1},
      {"seed", options.seed},
      {"quick", options.quick},
      {"vertices", nv},
      {"identities", n.identities},
      {"identity_parameters", mhPersonParameterNames()},
      {"joint_names", rig.skeleton.names},
      {"joint_parents", rig.skeleton.parents},
      {"expressions", expressions},
      {"face_units",
       {{"held_out", options.holdOutUnits},
        {"rig_share", options.faceRigShare},
        {"single_unit_samples", singleSamples}}},
      {"theta_columns", thetaNames},
      {"motion_capture",
       {{"clips", {"01_01.bvh", "Boxing_Toes.bvh"}},
        {"frame_stride", n.mocapStride},
        {"poses", mocapPoses},
        {"held_out", "01_03.bvh (never read here)"}}},
      {"sampled_body_poses", n.sampledPoses},
      {"shape_pca_explained_variance", report.explainedVariance},
      {"identity_self_intersections_max", report.identitySelfIntersectionsMax},
      {"subsets", subsetsJson}};
  writeFileAtomically(out + "/meta.json", meta.dump(2) + "\n");
  return report;
}

}  // namespace panoman
