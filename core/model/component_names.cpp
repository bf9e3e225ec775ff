#include "core/model/component_names.h"

#include <algorithm>
#include <map>

#include "core/base/error.h"

namespace panoman {

namespace {

/// "elbow_l" -> {"elbow", "left "}; no side suffix -> {name, ""}.
std::pair<std::string, std::string> splitSide(const std::string& joint) {
  if (joint.size() > 2 && joint[joint.size() - 2] == '_') {
    const char side = joint.back();
    if (side == 'l' || side == 'r')
      return {joint.substr(0, joint.size() - 2), side == 'l' ? "left " : "right "};
  }
  return {joint, ""};
}

/// "index2" -> "index 2".
std::string spacedDigits(const std::string& base) {
  const auto digit = std::find_if(base.begin(), base.end(), [](char c) { return c >= '0' && c <= '9'; });
  if (digit == base.begin() || digit == base.end()) return base;
  return std::string(base.begin(), digit) + " " + std::string(digit, base.end());
}

}  // namespace

std::string jointDisplayName(const std::string& joint) {
  const auto [base, side] = splitSide(joint);
  return side + spacedDigits(base);
}

std::string segmentDisplayName(const std::string& joint) {
  static const std::map<std::string, std::string> segments = {
      {"pelvis", "pelvis"},     {"spine1", "lower back"}, {"spine2", "waist"},
      {"spine3", "chest"},      {"neck", "neck"},         {"head", "head"},
      {"jaw", "jaw"},           {"eye", "eye"},           {"clavicle", "collarbone"},
      {"shoulder", "upper arm"}, {"elbow", "forearm"},    {"wrist", "hand"},
      {"hip", "thigh"},         {"knee", "shin"},         {"ankle", "foot"},
      {"toes", "toes"}};
  const auto [base, side] = splitSide(joint);
  const auto it = segments.find(base);
  // Finger joints move the phalanx beyond them: "index2_l" -> "left index 2".
  return side + (it != segments.end() ? it->second : spacedDigits(base));
}

namespace {

void checkWeights(const PanoManModel& model, const SkinningRig& skin) {
  if (skin.weights.rows() != model.numVertices() || skin.weights.cols() != model.numJoints())
    throw Error("component names: the skin weights are " + std::to_string(skin.weights.rows()) +
                " by " + std::to_string(skin.weights.cols()) + ", the model has " +
                std::to_string(model.numVertices()) + " vertices and " +
                std::to_string(model.numJoints()) + " joints");
}

}  // namespace

std::string regionOf(const PanoManModel& model, const SkinningRig& skin,
                     const Eigen::VectorXd& vertexWeight) {
  checkWeights(model, skin);
  const int nj = model.numJoints();
  const auto parentOf = [&](int j) { return model.jointParents[static_cast<std::size_t>(j)]; };
  Eigen::VectorXd score = Eigen::VectorXd::Zero(nj);
  for (Eigen::Index v = 0; v < vertexWeight.size() && v < skin.weights.rows(); ++v) {
    if (vertexWeight[v] == 0) continue;
    for (Eigen::SparseMatrix<double, Eigen::RowMajor>::InnerIterator w(skin.weights, v); w; ++w)
      score[w.col()] += vertexWeight[v] * w.value();
  }
  Eigen::Index top = 0;
  if (score.maxCoeff(&top) <= 0) return "nowhere";
  // The neighbour (parent or child) of the top bone that scores most.
  int neighbour = -1;
  for (int j = 0; j < nj; ++j)
    if ((j == parentOf(static_cast<int>(top)) || parentOf(j) == top) &&
        (neighbour < 0 || score[j] > score[neighbour]))
      neighbour = j;
  if (neighbour >= 0 && score[neighbour] >= kJointShare * (score[top] + score[neighbour])) {
    // The joint between the two bones is the child's.
    const int child = parentOf(neighbour) == top ? neighbour : static_cast<int>(top);
    return jointDisplayName(model.jointNames[static_cast<std::size_t>(child)]);
  }
  return segmentDisplayName(model.jointNames[static_cast<std::size_t>(top)]);
}

std::vector<ComponentName> nameComponents(const PanoManModel& model, const SkinningRig& skin) {
  checkWeights(model, skin);
  const Eigen::Index nv = model.numVertices();
  std::vector<ComponentName> names;
  for (const int g : {kGroupBody, kGroupHand})
    for (int k = 0; k < kModelKinds; ++k) {
      const Eigen::SparseMatrix<double>& M = model.components[k][g].comp;
      for (Eigen::Index c = 0; c < M.cols(); ++c) {
        Eigen::VectorXd magnitude = Eigen::VectorXd::Zero(nv);
        for (Eigen::SparseMatrix<double>::InnerIterator it(M, c); it; ++it)
          for (int end = 0; end < 2; ++end) {
            double& m = magnitude[model.edges(it.row(), end)];
            m = std::max(m, std::abs(it.value()));
          }
        ComponentName n;
        n.id = std::string(kModelGroupNames[g]) + "." + kModelKindNames[k] + "." +
               std::to_string(c);
        n.action = k == kKindRa ? "bend" : "stretch";
        n.region = regionOf(model, skin, magnitude);
        names.push_back(std::move(n));
      }
    }
  return names;
}

}  // namespace panoman
