#include "core/rig/mh_body.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>
#include <set>

#include "core/base/error.h"
#include "core/base/message_text.h"
#include "core/rig/plausible_pose.h"
#include "core/rig/pose_sampler.h"
#include "core/rig/template_rig.h"

namespace panoman {
namespace {

using Vec3 = Eigen::Vector3d;
using RowSparse = Eigen::SparseMatrix<double, Eigen::RowMajor>;

/// "name.L" -> ("name", "_l"), "name.R" -> ("name", "_r"), else (name, "").
std::pair<std::string, std::string> splitSide(const std::string& bone) {
  if (bone.size() > 2 && bone[bone.size() - 2] == '.') {
    const char s = bone.back();
    if (s == 'L') return {bone.substr(0, bone.size() - 2), "_l"};
    if (s == 'R') return {bone.substr(0, bone.size() - 2), "_r"};
  }
  return {bone, ""};
}

/// The template joint of a MakeHuman bone of the same anatomy (without side), or "" for an
/// extra bone. The spine: MakeHuman's spine05 .. spine01 run from the pelvis cube up; the
/// template's pelvis bone spans spine-4 .. spine-3 (spine04), spine1 spine03, and so on.
std::string directJoint(const std::string& stem) {
  static const std::map<std::string, std::string> direct = {
      {"root", "pelvis"},     {"spine05", "pelvis"},    {"spine04", "pelvis"},
      {"spine03", "spine1"},  {"spine02", "spine2"},    {"spine01", "spine3"},
      {"neck01", "neck"},     {"head", "head"},         {"jaw", "head"},
      {"eye", "head"},        {"clavicle", "clavicle"}, {"upperarm01", "shoulder"},
      {"lowerarm01", "elbow"}, {"wrist", "wrist"},      {"upperleg01", "hip"},
      {"lowerleg01", "knee"}, {"foot", "ankle"}};
  if (const auto it = direct.find(stem); it != direct.end()) return it->second;
  // finger<N>-<k>: N = 1 thumb .. 5 pinky, k = 1..3.
  if (stem.size() == 9 && stem.rfind("finger", 0) == 0 && stem[7] == '-') {
    static const char* const fingers[5] = {"thumb", "index", "middle", "ring", "pinky"};
    const int n = stem[6] - '1', k = stem[8] - '0';
    if (n >= 0 && n < 5 && k >= 1 && k <= 3) return fingers[n] + std::to_string(k);
  }
  if (stem.size() == 6 && stem.rfind("toe", 0) == 0 && stem.substr(4) == "-1") return "toes";
  return "";
}

/// Dense k by 3 positions of `rows` of V, x negated when `mirrored`.
Eigen::MatrixXd gather(const Points& V, const std::vector<int>& rows, bool mirrored) {
  Eigen::MatrixXd X(rows.size(), 3);
  for (std::size_t i = 0; i < rows.size(); ++i) X.row(static_cast<Eigen::Index>(i)) = V.row(rows[i]);
  if (mirrored) X.col(0) *= -1;
  return X;
}

std::vector<int> rowVertices(const RowSparse& R, int row, std::vector<double>* weights = nullptr) {
  std::vector<int> v;
  for (RowSparse::InnerIterator it(R, row); it; ++it) {
    v.push_back(static_cast<int>(it.col()));
    if (weights) weights->push_back(it.value());
  }
  return v;
}

std::string partnerName(const std::string& joint) {
  std::string n = joint;
  if (n.ends_with("_l")) n.back() = 'r';
  else if (n.ends_with("_r")) n.back() = 'l';
  return n;
}

}  // namespace

const std::vector<MhJointPair>& mhJointPairs() {
  static const std::vector<MhJointPair> pairs = [] {
    std::vector<MhJointPair> p = {{"head", "joint-head"}, {"neck", "joint-neck"}};
    const std::pair<const char*, const char*> limbs[] = {
        {"wrist", "hand"}, {"elbow", "elbow"}, {"shoulder", "shoulder"}, {"clavicle", "clavicle"},
        {"hip", "upper-leg"}, {"knee", "knee"}, {"ankle", "ankle"}, {"eye", "eye"}};
    const char* const fingers[5] = {"thumb", "index", "middle", "ring", "pinky"};
    for (const char* side : {"l", "r"}) {
      for (const auto& [joint, cube] : limbs)
        p.push_back({std::string(joint) + "_" + side, std::string("joint-") + side + "-" + cube});
      for (int n = 0; n < 5; ++n)
        for (int k = 1; k <= 3; ++k)
          p.push_back({fingers[n] + std::to_string(k) + "_" + side,
                       std::string("joint-") + side + "-finger-" + std::to_string(n + 1) + "-" +
                           std::to_string(k)});
    }
    return p;
  }();
  return pairs;
}

bool isFingerJoint(const std::string& joint) {
  for (const char* f : {"thumb", "index", "middle", "ring", "pinky"})
    if (joint.rfind(f, 0) == 0) return true;
  return false;
}

MhMacroParameters sampleMhMacro(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::exponential_distribution<double> e(1.0);
  MhMacroParameters p;
  p.gender = u(rng);
  p.age = u(rng);
  p.muscle = u(rng);
  p.weight = u(rng);
  p.height = u(rng);
  // Uniform on the simplex: normalised exponentials (shares stay in [0, 1]).
  const double a = e(rng), b = e(rng), c = e(rng), s = a + b + c;
  p.african = a / s;
  p.asian = b / s;
  p.caucasian = c / s;
  return p;
}

MhMacroParameters tonedMhMacro(const MhMacroParameters& p, double s) {
  const MhMacroParameters d;
  auto mix = [s](double a, double b) { return b + s * (a - b); };
  MhMacroParameters out;
  out.gender = mix(p.gender, d.gender);
  out.age = mix(p.age, d.age);
  out.muscle = mix(p.muscle, d.muscle);
  out.weight = mix(p.weight, d.weight);
  out.height = mix(p.height, d.height);
  const double sum = p.african + p.asian + p.caucasian;
  out.african = mix(p.african / sum, d.african);
  out.asian = mix(p.asian / sum, d.asian);
  out.caucasian = mix(p.caucasian / sum, d.caucasian);
  return out;
}

Eigen::VectorXd mhPersonVector(const MhPerson& person) {
  const MhMacroParameters& m = person.macro;
  const Eigen::VectorXd local = person.local.toVector();
  Eigen::VectorXd v(8 + local.size());
  v << m.gender, m.age, m.muscle, m.weight, m.african, m.asian, m.caucasian, m.height, local;
  return v;
}

const std::vector<std::string>& mhPersonParameterNames() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n = {"mh_gender",   "mh_age",   "mh_muscle",    "mh_weight",
                                  "mh_african",  "mh_asian", "mh_caucasian", "mh_height"};
    for (const std::string& l : IdentityParams::names()) n.push_back(l);
    return n;
  }();
  return names;
}

IdentityParams sampleMhLocalVariation(std::mt19937_64& rng, double scale) {
  IdentityParams p = sampleIdentity(rng);
  p.height = 0;
  return p.scaled(scale);
}

MhBodyMaker::MhBodyMaker(const MakeHumanAssets& mh, double floorY_m)
    : base_(mh.base), targets_(mh.targets), floorY_m_(floorY_m) {
  if (base_.positions.rows() < kMhBodyVertexCount)
    throw Error(mh.dir + "/3dobjs/base.obj: fewer vertices than the template's " +
                std::to_string(kMhBodyVertexCount));
  for (const MhJointPair& p : mhJointPairs()) {
    const int g = base_.groupIndex(p.cube);
    if (g < 0) throw Error(mh.dir + "/3dobjs/base.obj: no group " + p.cube);
    pairCubeVertices_.push_back(base_.groups[g].vertices);
  }
}

Points MhBodyMaker::macroVertices(const MhMacroParameters& p) const {
  Points V = mhToTemplateMetres(applyMhTargets(base_.positions, targets_, mhMacroTargetWeights(p)));
  const double lift = floorY_m_ - V.topRows(kMhBodyVertexCount).col(1).minCoeff();
  V.col(1).array() += lift;
  return V;
}

Points MhBodyMaker::body(const Points& all) { return all.topRows(kMhBodyVertexCount); }

Points MhBodyMaker::pairJoints(const Points& all) const {
  Points J(static_cast<Eigen::Index>(pairCubeVertices_.size()), 3);
  for (std::size_t j = 0; j < pairCubeVertices_.size(); ++j) {
    Vec3 c = Vec3::Zero();
    for (int v : pairCubeVertices_[j]) c += all.row(v).transpose();
    J.row(static_cast<Eigen::Index>(j)) = c / static_cast<double>(pairCubeVertices_[j].size());
  }
  return J;
}

Eigen::Vector3d MhBodyMaker::cubeCentroid(const Points& all, const std::string& cube) const {
  const int g = base_.groupIndex(cube);
  if (g < 0) throw Error("MakeHuman base mesh has no group '" + messageText(cube) + "'");
  Vec3 c = Vec3::Zero();
  for (int v : base_.groups[g].vertices) c += all.row(v).transpose();
  return c / static_cast<double>(base_.groups[g].vertices.size());
}

Points MhBodyMaker::personRest(const MhPerson& person, const Triangles& F,
                               const Skeleton& skeleton, const RowSparse& weights) const {
  Points V = body(macroVertices(person.macro));
  if (person.local.toVector().isZero()) return V;
  const Joints joints{skeleton.names, skeleton.parents, regressJoints(skeleton, V)};
  Points out = IdentityGenerator(V, F, joints, weights).make(person.local).V;
  out.col(1).array() += floorY_m_ - out.col(1).minCoeff();
  return out;
}

std::vector<int> mhBoneJoints(const MhSkeleton& mhSkeleton, const Skeleton& skeleton) {
  const int nb = static_cast<int>(mhSkeleton.bones.size());
  std::vector<int> out(nb, -1);
  for (int b = 0; b < nb; ++b) {
    // Walk up to the nearest bone with a counterpart (parents form no cycle: the reader checks).
    for (int a = b; a >= 0; a = mhSkeleton.bones[a].parentIndex) {
      const auto [stem, side] = splitSide(mhSkeleton.bones[a].name);
      const std::string joint = directJoint(stem);
      if (joint.empty()) continue;
      out[b] = skeleton.index(joint + (joint == "pelvis" || joint.starts_with("spine") ||
                                               joint == "neck" || joint == "head"
                                           ? std::string()
                                           : side));
      break;
    }
    if (out[b] < 0)
      throw Error("MakeHuman bone '" + messageText(mhSkeleton.bones[b].name) +
                  "' has no ancestor that maps to a template joint");
  }
  return out;
}

RowSparse mhSkinWeights(const MhWeights& weights, const MhSkeleton& mhSkeleton,
                        const Skeleton& skeleton, int vertexCount, double minWeight) {
  const std::vector<int> boneJoint = mhBoneJoints(mhSkeleton, skeleton);
  const int nj = skeleton.numJoints();
  Eigen::MatrixXd W = Eigen::MatrixXd::Zero(vertexCount, nj);
  for (const auto& [bone, pairs] : weights.bones) {
    const int b = mhSkeleton.boneIndex(bone);
    if (b < 0) throw Error("MakeHuman weights name bone '" + messageText(bone) + "', not in the skeleton");
    for (const auto& [v, w] : pairs)
      if (v < vertexCount) W(v, boneJoint[b]) += w;
  }
  std::vector<Eigen::Triplet<double>> t;
  for (int v = 0; v < vertexCount; ++v) {
    double sum = W.row(v).sum();
    if (!(sum > 0)) throw Error("MakeHuman weights give vertex " + std::to_string(v) + " no bone");
    W.row(v) /= sum;
    sum = 0;
    for (int j = 0; j < nj; ++j) {
      if (W(v, j) < minWeight) W(v, j) = 0;
      sum += W(v, j);
    }
    for (int j = 0; j < nj; ++j)
      if (W(v, j) > 0) t.emplace_back(v, j, W(v, j) / sum);
  }
  RowSparse out(vertexCount, nj);
  out.setFromTriplets(t.begin(), t.end());
  return out;
}

RowSparse symmetrisedSkinWeights(const RowSparse& W, const std::vector<int>& mirror,
                                 const std::vector<std::string>& names) {
  if (static_cast<Eigen::Index>(mirror.size()) != W.rows() ||
      static_cast<Eigen::Index>(names.size()) != W.cols())
    throw Error("symmetrised skin weights: the mirror map or the names do not fit the weights");
  const int nj = static_cast<int>(names.size());
  std::vector<int> partner(nj);
  for (int j = 0; j < nj; ++j) {
    const auto it = std::find(names.begin(), names.end(), partnerName(names[j]));
    partner[j] = it == names.end() ? j : static_cast<int>(it - names.begin());
  }
  std::vector<Eigen::Triplet<double>> t;
  for (int v = 0; v < W.outerSize(); ++v)
    for (RowSparse::InnerIterator it(W, v); it; ++it) {
      t.emplace_back(v, static_cast<int>(it.col()), 0.5 * it.value());
      t.emplace_back(mirror[v], partner[it.col()], 0.5 * it.value());
    }
  RowSparse out(W.rows(), W.cols());
  out.setFromTriplets(t.begin(), t.end());
  return out;
}

namespace {

/// One posed body for the regressor fit: its rest, the skinned pose, and every joint's global
/// rigid motion x' = R x + t.
struct PosedBody {
  Points rest, posed;
  std::vector<Eigen::Matrix3d> R;
  std::vector<Vec3> t;
};

/// `posesEach` poses of each of `people` (rest bodies), skinned with `weights` on joints
/// regressed by `skeleton`.
std::vector<PosedBody> posedBodies(const std::vector<Points>& people, int posesEach,
                                   const Skeleton& skeleton, const RowSparse& weights,
                                   const Topology& topo, std::uint64_t seed) {
  std::vector<PosedBody> out;
  for (std::size_t i = 0; i < people.size(); ++i) {
    SkinningRig skin;
    skin.joints = Joints{skeleton.names, skeleton.parents, regressJoints(skeleton, people[i])};
    skin.weights = weights;
    setTwistJoints(skin, people[i], twistJointNames());
    const std::vector<JointFrame> frames = anatomicalFrames(skin.joints);
    std::mt19937_64 rng(seed * 7919ULL + i);
    for (int k = 0; k < posesEach; ++k) {
      // A body pose with a hand gesture on it (the gesture rotates only finger joints, which
      // the body pose leaves at rest).
      SkeletonPose drawn = sampleBodyPose(skin.joints, frames, rng);
      const SkeletonPose hands = sampleHandPose(skin.joints, frames, rng);
      for (std::size_t j = 0; j < drawn.local.size(); ++j)
        drawn.local[j] = drawn.local[j] * hands.local[j];
      PlausiblePose p = makePlausible(topo, people[i], people[i], skin, drawn);
      PosedBody b{people[i], std::move(p.V), {}, {}};
      skeletonTransforms(skin.joints, p.pose, b.R, b.t);
      out.push_back(std::move(b));
    }
  }
  return out;
}

/// Rows of `b`: the skinned positions minus the rigid motion of bone `bone` (x negated when
/// `mirrored`), k by 3.
Eigen::MatrixXd boneOffsets(const PosedBody& b, const std::vector<int>& rows, int bone,
                            bool mirrored) {
  Eigen::MatrixXd X(rows.size(), 3);
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const Vec3 x = b.rest.row(rows[i]).transpose();
    const Vec3 moved =
        bone < 0
            ? x
            : Vec3(b.R[static_cast<std::size_t>(bone)] * x + b.t[static_cast<std::size_t>(bone)]);
    X.row(static_cast<Eigen::Index>(i)) = b.posed.row(rows[i]) - moved.transpose();
  }
  if (mirrored) X.col(0) *= -1;
  return X;
}

}  // namespace

Skeleton fitMhJointRegressor(const Skeleton& geometric, const MakeHumanAssets& mh,
                             const Points& templateV, const Triangles& F,
                             const MhJointFitOptions& options, MhJointFitReport* report) {
  if (options.people < 1 || options.validationPeople < 1 || options.nearestVertices < 1 ||
      options.posedPeople < 0 || options.posedPeople > options.people ||
      (options.posedPeople > 0 && options.posesPerPerson < 1))
    throw Error(
        "joint regressor fit: needs at least one training and one validation person, "
        "and at most as many posed people as people");
  const int nv = static_cast<int>(templateV.rows());
  if (nv != kMhBodyVertexCount || geometric.regressor.cols() != nv)
    throw Error("joint regressor fit: the template and the skeleton must have " +
                std::to_string(kMhBodyVertexCount) + " vertices");
  const MhBodyMaker maker(mh, templateV.col(1).minCoeff());
  const std::vector<int> mirror = mirrorMap(templateV);

  // The people: the default human first, then draws; their body vertices and cube centroids.
  auto draw = [&](int count, std::uint64_t stream, bool withDefault) {
    std::vector<std::pair<Points, Points>> people;
    if (withDefault) {
      const Points all = maker.macroVertices(MhMacroParameters{});
      people.emplace_back(MhBodyMaker::body(all), maker.pairJoints(all));
    }
    std::mt19937_64 rng(options.seed * 1000003ULL + stream);
    for (int i = 0; i < count; ++i) {
      const Points all = maker.macroVertices(sampleMhMacro(rng));
      people.emplace_back(MhBodyMaker::body(all), maker.pairJoints(all));
    }
    return people;
  };
  const auto train = draw(options.people, 1, true);
  const auto validation = draw(options.validationPeople, 2, false);

  // Posed bodies, skinned on the joints of the rows fitted on rest bodies alone.
  std::vector<PosedBody> posedTrain, posedValidation;
  Skeleton restOnly;
  if (options.posedPeople > 0) {
    MhJointFitOptions rest = options;
    rest.posedPeople = 0;
    MhJointFitReport restReport;
    restOnly = fitMhJointRegressor(geometric, mh, templateV, F, rest, &restReport);
    if (report) report->restOnlyMm = restReport.validationMm;
    const Topology topo(F, nv, "template");
    const RowSparse weights = symmetrisedSkinWeights(
        mhSkinWeights(mh.weights, mh.skeleton, geometric, nv), mirror, geometric.names);
    std::vector<Points> pt, pv;
    for (int i = 0; i < options.posedPeople; ++i)
      pt.push_back(train[static_cast<std::size_t>(i)].first);
    const int nvp = std::max(1, std::min(options.validationPeople, options.posedPeople / 4));
    for (int i = 0; i < nvp; ++i) pv.push_back(validation[static_cast<std::size_t>(i)].first);
    posedTrain = posedBodies(pt, options.posesPerPerson, restOnly, weights, topo, options.seed);
    posedValidation =
        posedBodies(pv, options.posesPerPerson, restOnly, weights, topo, options.seed + 1);
  }
  const bool posed = !posedTrain.empty();

  const std::vector<MhJointPair>& pairs = mhJointPairs();
  std::map<std::string, int> pairOf;
  for (std::size_t p = 0; p < pairs.size(); ++p) pairOf[pairs[p].joint] = static_cast<int>(p);

  const double lambdas[] = {1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 1e-1, 1.0};
  std::map<int, std::pair<std::vector<int>, Eigen::VectorXd>> rows;  // joint -> (support, w)
  for (std::size_t p = 0; p < pairs.size(); ++p) {
    const std::string& name = pairs[p].joint;
    if (name.ends_with("_r")) continue;  // the mirror of the left row
    const int j = geometric.index(name);
    const bool midline = !name.ends_with("_l");
    const int pr = pairOf.at(midline ? name : partnerName(name));
    // Support: the geometric row's vertices and the nearest body vertices to the cube.
    std::vector<double> w0v;
    std::vector<int> support = rowVertices(geometric.regressor, j, &w0v);
    std::map<int, double> w0map;
    for (std::size_t i = 0; i < support.size(); ++i) w0map[support[i]] = w0v[i];
    const Vec3 cube = train[0].second.row(static_cast<Eigen::Index>(p)).transpose();
    std::vector<int> order(nv);
    std::iota(order.begin(), order.end(), 0);
    const int k = std::min(options.nearestVertices, nv);
    std::partial_sort(order.begin(), order.begin() + k, order.end(), [&](int a, int b) {
      return (templateV.row(a).transpose() - cube).squaredNorm() <
             (templateV.row(b).transpose() - cube).squaredNorm();
    });
    std::set<int> s(support.begin(), support.end());
    s.insert(order.begin(), order.begin() + k);
    if (midline)
      for (int v : std::vector<int>(s.begin(), s.end())) s.insert(mirror[v]);
    support.assign(s.begin(), s.end());
    const int n = static_cast<int>(support.size());
    std::vector<int> mirrored(n);
    for (int i = 0; i < n; ++i) mirrored[i] = mirror[support[i]];
    Eigen::VectorXd w0 = Eigen::VectorXd::Zero(n);
    for (int i = 0; i < n; ++i)
      if (const auto it = w0map.find(support[i]); it != w0map.end()) w0[i] = it->second;

    // Equations of one person: own side on the support, the partner side mirrored onto it.
    auto equations = [&](const std::pair<Points, Points>& person, auto&& use) {
      use(gather(person.first, support, false),
          Vec3(person.second.row(static_cast<Eigen::Index>(p)).transpose()));
      Vec3 c = person.second.row(pr).transpose();
      c.x() = -c.x();
      use(gather(person.first, mirrored, true), c);
    };
    Eigen::MatrixXd A = Eigen::MatrixXd::Zero(n, n);
    Eigen::VectorXd b = Eigen::VectorXd::Zero(n);
    for (const auto& person : train)
      equations(person, [&](Eigen::MatrixXd X, const Vec3& c) {
        const Eigen::RowVector3d mean = X.colwise().mean();
        const Vec3 r = X.transpose() * w0 - c;  // affine: unchanged by centring
        X.rowwise() -= mean;
        A += X * X.transpose();
        b += X * r;
      });
    // Equations of one posed body: the regressed joint's offset from the posed skeleton's,
    // D^T w with target 0, on both sides as above.
    const int parent = geometric.parents[static_cast<std::size_t>(j)];
    const int partnerJoint = midline ? j : geometric.index(partnerName(name));
    const int partnerParent = geometric.parents[static_cast<std::size_t>(partnerJoint)];
    auto posedEquations = [&](const PosedBody& body, auto&& use) {
      use(boneOffsets(body, support, parent, false), Vec3(Vec3::Zero()));
      use(boneOffsets(body, mirrored, partnerParent, true), Vec3(Vec3::Zero()));
    };
    Eigen::MatrixXd Ap = Eigen::MatrixXd::Zero(n, n);
    Eigen::VectorXd bp = Eigen::VectorXd::Zero(n);
    for (const PosedBody& body : posedTrain)
      posedEquations(body, [&](Eigen::MatrixXd X, const Vec3& c) {
        const Eigen::RowVector3d mean = X.colwise().mean();
        const Vec3 r = X.transpose() * w0 - c;
        X.rowwise() -= mean;
        Ap += X * X.transpose();
        bp += X * r;
      });
    // mu per posed equation relative to a rest one, times the ratio of their counts: mu = 1
    // weighs all posed bodies together as much as all rest bodies.
    const double ratio =
        posed ? static_cast<double>(train.size()) / static_cast<double>(posedTrain.size()) : 0.0;
    const std::vector<double> mus =
        posed ? std::vector<double>{0.0, 0.1, 0.3, 1.0, 3.0, 10.0, 30.0} : std::vector<double>{0.0};
    auto validationErrors = [&](const Eigen::VectorXd& w) {
      double err = 0, perr = 0;
      int terms = 0, pterms = 0;
      for (const auto& person : validation)
        equations(person, [&](const Eigen::MatrixXd& X, const Vec3& c) {
          err += (X.transpose() * w - c).norm();
          ++terms;
        });
      for (const PosedBody& body : posedValidation)
        posedEquations(body, [&](const Eigen::MatrixXd& X, const Vec3& c) {
          perr += (X.transpose() * w - c).norm();
          ++pterms;
        });
      return std::pair<double, double>{err / terms, pterms ? perr / pterms : 0.0};
    };
    const double scale = A.trace() / n;
    double bestErr = std::numeric_limits<double>::infinity(), bestLambda = 0, bestScore = bestErr;
    double bestPosedErr = 0, bestMu = 0;
    Eigen::VectorXd best = w0;
    for (const double posedWeight : mus)
      for (const double lambda : lambdas) {
        Eigen::MatrixXd M = A + (posedWeight * ratio) * Ap;
        M.diagonal().array() += lambda * scale;
        const Eigen::LLT<Eigen::MatrixXd> llt(M);
        const Eigen::VectorXd ones = Eigen::VectorXd::Ones(n);
        const Eigen::VectorXd mb = llt.solve(b + (posedWeight * ratio) * bp), m1 = llt.solve(ones);
        const double mu = -ones.dot(mb) / ones.dot(m1);
        Eigen::VectorXd w = w0 - mb - mu * m1;
        if (midline) {  // exactly mirror-symmetric: the mean of w and its mirror image
          Eigen::VectorXd ws(n);
          for (int i = 0; i < n; ++i) {
            const auto at = std::lower_bound(support.begin(), support.end(), mirrored[i]);
            ws[i] = 0.5 * (w[i] + w[at - support.begin()]);
          }
          w = ws;
        }
        const auto [err, perr] = validationErrors(w);
        // Where the joint is at rest and where it stays when posed count alike.
        if (err + perr < bestScore)
          bestScore = err + perr, bestErr = err, bestPosedErr = perr, bestLambda = lambda,
          bestMu = posedWeight, best = w;
      }
    rows[j] = {support, best};
    if (!midline) {
      std::vector<int> sr(n);
      for (int i = 0; i < n; ++i) sr[i] = mirror[support[i]];
      rows[geometric.index(partnerName(name))] = {sr, best};
    }
    if (report) {
      double geo = 0;
      int terms = 0;
      for (const auto& person : validation)
        equations(person, [&](const Eigen::MatrixXd& X, const Vec3& c) {
          geo += (X.transpose() * w0 - c).norm();
          ++terms;
        });
      report->joints.push_back(name);
      report->validationMm.push_back(1000 * bestErr);
      report->geometricMm.push_back(1000 * geo / terms);
      report->lambda = std::max(report->lambda, bestLambda);
      if (posed) {
        report->posedMm.push_back(1000 * bestPosedErr);
        report->posedWeight.push_back(bestMu);
        // The rest-only row, measured on the same posed bodies.
        Eigen::VectorXd wr = Eigen::VectorXd::Zero(n);
        for (RowSparse::InnerIterator it(restOnly.regressor, j); it; ++it) {
          const auto at =
              std::lower_bound(support.begin(), support.end(), static_cast<int>(it.col()));
          if (at != support.end() && *at == it.col()) wr[at - support.begin()] = it.value();
        }
        report->posedRestOnlyMm.push_back(1000 * validationErrors(wr).second);
      }
    }
  }

  Skeleton out = geometric;
  std::vector<Eigen::Triplet<double>> t;
  for (int j = 0; j < geometric.numJoints(); ++j) {
    if (const auto it = rows.find(j); it != rows.end()) {
      for (std::size_t i = 0; i < it->second.first.size(); ++i)
        if (it->second.second[static_cast<Eigen::Index>(i)] != 0)
          t.emplace_back(j, it->second.first[i], it->second.second[static_cast<Eigen::Index>(i)]);
    } else {
      for (RowSparse::InnerIterator it2(geometric.regressor, j); it2; ++it2)
        t.emplace_back(j, static_cast<int>(it2.col()), it2.value());
    }
  }
  out.regressor = RowSparse(geometric.numJoints(), nv);
  out.regressor.setFromTriplets(t.begin(), t.end());
  // Sums are 1 up to rounding; make them exact to the last bits, as validateSkeleton asks.
  for (int j = 0; j < out.numJoints(); ++j) {
    double sum = 0;
    for (RowSparse::InnerIterator it(out.regressor, j); it; ++it) sum += it.value();
    for (RowSparse::InnerIterator it(out.regressor, j); it; ++it) it.valueRef() /= sum;
  }
  validateSkeleton(out, nv, "fitted joint regressor");
  return out;
}

}  // namespace panoman
