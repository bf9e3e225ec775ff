#include "core/solve/ik_handle.h"

#include <ceres/ceres.h>

#include <algorithm>
#include <cmath>
#include <memory>

#include "core/base/error.h"

namespace panoman {
namespace {

using Vec3 = Eigen::Vector3d;

constexpr double kMmPerM = 1000.0;

int indexOf(const Joints& joints, const std::string& name) {
  const auto it = std::find(joints.names.begin(), joints.names.end(), name);
  return it == joints.names.end() ? -1 : static_cast<int>(it - joints.names.begin());
}

// The chain of a handle by joint names; empty when the skeleton lacks one of them.
std::vector<int> chainOf(const Joints& joints, std::initializer_list<const char*> names) {
  std::vector<int> chain;
  for (const char* n : names) {
    const int j = indexOf(joints, n);
    if (j < 0) return {};
    chain.push_back(j);
  }
  return chain;
}

// A goal: joint `joint` at `target` (m).
struct Goal {
  int joint;
  Vec3 target;
};

// The residuals of the header's energy: per goal its position error (mm), per free angle
// sqrt(mu) times its change (degrees). Parameter blocks: one of 3 angles per free joint, then
// the root's translation (m) when it is free.
class HandleCost {
 public:
  HandleCost(const Joints& joints, const std::vector<JointAxes>& axes, const SkeletonPose& base,
             const std::vector<int>& free, bool moveRoot, const std::vector<Goal>& goals,
             const std::vector<Vec3>& start, double prior)
      : joints_(joints),
        axes_(axes),
        base_(base),
        free_(free),
        moveRoot_(moveRoot),
        goals_(goals),
        start_(start),
        sqrtPrior_(std::sqrt(prior)) {}

  int numResiduals() const { return static_cast<int>(3 * (goals_.size() + free_.size())); }

  bool operator()(double const* const* p, double* r) const {
    SkeletonPose pose = base_;
    for (std::size_t k = 0; k < free_.size(); ++k) {
      const auto j = static_cast<std::size_t>(free_[k]);
      pose.local[j] = rotationFromAngles(axes_[j], Vec3(p[k][0], p[k][1], p[k][2]));
    }
    if (moveRoot_) {
      const double* t = p[free_.size()];
      pose.rootTranslation = Vec3(t[0], t[1], t[2]);
    }
    const Points J = posedJoints(joints_, pose);
    int i = 0;
    for (const Goal& g : goals_) {
      const Vec3 d = (J.row(g.joint).transpose() - g.target) * kMmPerM;
      for (int c = 0; c < 3; ++c) r[i++] = d[c];
    }
    for (std::size_t k = 0; k < free_.size(); ++k)
      for (int c = 0; c < 3; ++c) r[i++] = sqrtPrior_ * (p[k][c] - start_[k][c]);
    return true;
  }

 private:
  const Joints& joints_;
  const std::vector<JointAxes>& axes_;
  const SkeletonPose& base_;
  const std::vector<int>& free_;
  bool moveRoot_;
  const std::vector<Goal>& goals_;
  const std::vector<Vec3>& start_;
  double sqrtPrior_;
};

}  // namespace

std::vector<IkHandle> ikHandles(const Joints& joints) {
  struct Spec {
    const char* name;
    const char* joint;
    std::initializer_list<const char*> chain;
    bool moveRoot;
    bool hinge;
  };
  const Spec specs[] = {
      {"hand_l", "wrist_l", {"shoulder_l", "elbow_l"}, false, true},
      {"hand_r", "wrist_r", {"shoulder_r", "elbow_r"}, false, true},
      {"foot_l", "ankle_l", {"hip_l", "knee_l"}, false, true},
      {"foot_r", "ankle_r", {"hip_r", "knee_r"}, false, true},
      {"head", "head", {"spine1", "spine2", "spine3", "neck"}, false, false},
      {"pelvis", "pelvis", {}, true, false},
  };
  std::vector<IkHandle> out;
  for (const Spec& s : specs) {
    IkHandle h;
    h.name = s.name;
    h.joint = indexOf(joints, s.joint);
    h.chain = chainOf(joints, s.chain);
    h.moveRoot = s.moveRoot;
    h.hinge = s.hinge;
    if (h.joint < 0 || h.chain.size() != s.chain.size()) continue;
    if (h.moveRoot && h.joint != 0) continue;  // the pelvis handle holds the root
    out.push_back(std::move(h));
  }
  return out;
}

const IkHandle* findIkHandle(const std::vector<IkHandle>& handles, const std::string& name) {
  for (const IkHandle& h : handles)
    if (h.name == name) return &h;
  return nullptr;
}

IkHandleResult solveIkHandle(const Joints& joints, const std::vector<JointAxes>& axes,
                             const IkHandlePose& start, const IkHandle& handle, const Vec3& target,
                             const IkHandleOptions& options) {
  const int J = static_cast<int>(joints.names.size());
  if (static_cast<int>(axes.size()) != J || static_cast<int>(joints.parents.size()) != J ||
      joints.rest.rows() != J)
    throw Error("IK handle: the joint frames, the tree and the skeleton differ in size");
  const auto inRange = [J](int j) { return j >= 0 && j < J; };
  if (!inRange(handle.joint)) throw Error("IK handle '" + handle.name + "': no such joint");
  for (int j : handle.chain)
    if (!inRange(j)) throw Error("IK handle '" + handle.name + "': a chain joint is out of range");
  if (!target.allFinite()) throw Error("IK handle '" + handle.name + "': the target is not finite");
  if (!start.rootTranslation.allFinite())
    throw Error("IK handle: the root translation is not finite");
  if (!(options.prior >= 0) || options.iterations < 0)
    throw Error("IK handle: the prior must be >= 0 and the iterations >= 0");

  SkeletonPose base = poseFromAngles(joints, axes, start.degrees);
  base.rootTranslation = start.rootTranslation;
  const Points startJoints = posedJoints(joints, base);

  // The free joints: the handle's chain, then the legs of the pinned feet (the dragged foot's
  // own pin aside); each once.
  std::vector<int> free = handle.chain;
  std::vector<Goal> goals = {{handle.joint, target}};
  const auto addFree = [&](int j) {
    if (std::find(free.begin(), free.end(), j) == free.end()) free.push_back(j);
  };
  const auto isAncestor = [&](int a, int j) {
    for (; j >= 0; j = joints.parents[static_cast<std::size_t>(j)])
      if (j == a) return true;
    return false;
  };
  for (int ankle : options.pinnedAnkles) {
    if (!inRange(ankle)) throw Error("IK handle: a pinned ankle is out of range");
    if (ankle == handle.joint) continue;
    // A foot the handle cannot move (no chain joint above it, the root held) stays anyway.
    const bool moves = handle.moveRoot || std::any_of(handle.chain.begin(), handle.chain.end(),
                                                      [&](int c) { return isAncestor(c, ankle); });
    if (!moves) continue;
    goals.push_back({ankle, startJoints.row(ankle).transpose()});
    for (int c = 0; c < J; ++c)  // its toes: the foot's orientation
      if (joints.parents[static_cast<std::size_t>(c)] == ankle)
        goals.push_back({c, startJoints.row(c).transpose()});
    // The leg above it, below the root (hip, knee, ankle), root side first.
    std::vector<int> leg;
    for (int j = ankle; j > 0; j = joints.parents[static_cast<std::size_t>(j)]) leg.push_back(j);
    for (auto it = leg.rbegin(); it != leg.rend(); ++it) addFree(*it);
  }
  if (free.empty() && !handle.moveRoot)
    throw Error("IK handle '" + handle.name + "': nothing to move (no chain, root held)");

  std::vector<Vec3> x0(free.size());
  std::vector<std::vector<double>> blocks(free.size() + (handle.moveRoot ? 1 : 0));
  for (std::size_t k = 0; k < free.size(); ++k) {
    const auto j = static_cast<std::size_t>(free[k]);
    const auto it = start.degrees.find(joints.names[j]);
    x0[k] = clampToLimits(axes[j], it == start.degrees.end() ? Vec3::Zero() : it->second);
    blocks[k] = {x0[k].x(), x0[k].y(), x0[k].z()};
  }
  if (handle.hinge && handle.chain.size() >= 2) {
    // The reach first (header): the hinge's flexion at which the chain's root-to-handle
    // distance is the target's, searched over its range; the prior still pulls towards x0.
    const std::size_t hk = handle.chain.size() - 1;
    const auto hj = static_cast<std::size_t>(handle.chain[hk]);
    const int root = handle.chain.front();
    const double want = (target - startJoints.row(root).transpose()).norm();
    SkeletonPose p = base;
    const auto reachAt = [&](double flex) {
      p.local[hj] = rotationFromAngles(axes[hj], Vec3(flex, blocks[hk][1], blocks[hk][2]));
      const Points P = posedJoints(joints, p);
      return std::abs((P.row(handle.joint) - P.row(root)).norm() - want);
    };
    const double lo = axes[hj].lower_deg.x(), hi = axes[hj].upper_deg.x();
    double best = blocks[hk][0], bestErr = reachAt(best);
    constexpr int kSamples = 36;
    for (int i = 0; i <= kSamples; ++i) {
      const double flex = lo + (hi - lo) * i / kSamples;
      const double err = reachAt(flex);
      if (err < bestErr - 1e-9) {
        bestErr = err;
        best = flex;
      }
    }
    // Refine within a sample's width by golden-section search.
    double a = std::max(lo, best - (hi - lo) / kSamples),
           b = std::min(hi, best + (hi - lo) / kSamples);
    for (int i = 0; i < 30; ++i) {
      const double m1 = b - 0.618034 * (b - a), m2 = a + 0.618034 * (b - a);
      if (reachAt(m1) < reachAt(m2))
        b = m2;
      else
        a = m1;
    }
    if (reachAt(0.5 * (a + b)) <= bestErr) best = 0.5 * (a + b);
    blocks[hk][0] = best;
  }
  if (handle.moveRoot)
    blocks.back() = {start.rootTranslation.x(), start.rootTranslation.y(),
                     start.rootTranslation.z()};

  auto* functor =
      new HandleCost(joints, axes, base, free, handle.moveRoot, goals, x0, options.prior);
  auto* cost = new ceres::DynamicNumericDiffCostFunction<HandleCost, ceres::CENTRAL>(
      functor, ceres::TAKE_OWNERSHIP);
  std::vector<double*> params;
  for (auto& b : blocks) {
    cost->AddParameterBlock(3);
    params.push_back(b.data());
  }
  cost->SetNumResiduals(functor->numResiduals());
  ceres::Problem problem;
  problem.AddResidualBlock(cost, nullptr, params);
  for (std::size_t k = 0; k < free.size(); ++k) {
    const JointAxes& a = axes[static_cast<std::size_t>(free[k])];
    for (int c = 0; c < 3; ++c) {
      problem.SetParameterLowerBound(params[k], c, a.lower_deg[c]);
      problem.SetParameterUpperBound(params[k], c, a.upper_deg[c]);
    }
  }
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_QR;
  so.max_num_iterations = options.iterations;
  so.function_tolerance = 1e-10;
  so.parameter_tolerance = 1e-10;
  so.logging_type = ceres::SILENT;
  so.num_threads = 1;
  ceres::Solver::Summary summary;
  if (options.iterations > 0) ceres::Solve(so, &problem, &summary);

  IkHandleResult res;
  res.pose = start;
  for (std::size_t k = 0; k < free.size(); ++k) {
    const auto j = static_cast<std::size_t>(free[k]);
    const Vec3 d = clampToLimits(axes[j], Vec3(blocks[k][0], blocks[k][1], blocks[k][2]));
    // A joint at rest that the solve left at rest stays unnamed (no pose by joints is started
    // by a drag that moves nothing).
    if (d.isZero(0) && !start.degrees.count(joints.names[j])) continue;
    res.pose.degrees[joints.names[j]] = d;
  }
  if (handle.moveRoot)
    res.pose.rootTranslation = Vec3(blocks.back()[0], blocks.back()[1], blocks.back()[2]);
  SkeletonPose posed = poseFromAngles(joints, axes, res.pose.degrees);
  posed.rootTranslation = res.pose.rootTranslation;
  res.joints = posedJoints(joints, posed);
  res.error_m = (res.joints.row(handle.joint).transpose() - target).norm();
  for (std::size_t g = 1; g < goals.size(); ++g)
    res.pinError_m = std::max(
        res.pinError_m, (res.joints.row(goals[g].joint).transpose() - goals[g].target).norm());
  res.iterations = static_cast<int>(summary.iterations.size());
  return res;
}

}  // namespace panoman
