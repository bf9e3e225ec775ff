#include "core/model/face_labels.h"

#include <algorithm>
#include <cmath>

#include "core/base/error.h"
#include "core/geometry/rla.h"
#include "core/rig/mh_body.h"

namespace panoman {
namespace {

using Eigen::Index;

std::vector<FacePresetRecipe> makeRecipes() {
  struct Def {
    std::string name;
    bool sided;  // the units below are the left side's; the right is their mirror image
    std::vector<std::pair<std::string, double>> units;
  };
  const std::vector<Def> defs = {
      {"smile", true, {{"MouthLeftPullUp", 1.0}, {"LeftCheekUp", 0.6}}},
      {"frown", true, {{"MouthLeftPullDown", 1.0}, {"LeftBrowDown", 0.6}}},
      {"blink", true, {{"eye-left-closure", 1.0}}},
      {"squint", true, {{"LeftLowerLidUp", 1.0}, {"LeftCheekUp", 0.4}}},
      {"eye-wide", true, {{"eye-left-opened-up", 1.0}}},
      {"brows-up", true, {{"eyebrows-left-up", 1.0}}},
      {"brows-inner-up", true, {{"eyebrows-left-inner-up", 1.0}}},
      {"brows-down", true, {{"eyebrows-left-down", 1.0}}},
      {"nose-flare", true, {{"nose-left-dilatation", 1.0}}},
      {"jaw-side", true, {{"ChinLeft", 1.0}}},
      {"mouth-side", true, {{"MouthMoveLeft", 1.0}}},
      {"jaw-open", false, {{"JawDrop", 1.0}}},
      {"mouth-open", false, {{"mouth-open", 1.0}}},
      {"kiss", false, {{"LipsKiss", 1.0}}},
      {"sneer", false, {{"NoseWrinkler", 1.0}}},
      {"cheeks-puff", false, {{"CheeksPump", 1.0}}},
      {"lips-press", false, {{"mouth-compression", 1.0}}},
      {"pout", false, {{"mouth-protusion", 1.0}}},
  };
  std::vector<FacePresetRecipe> out;
  for (const Def& d : defs) {
    if (!d.sided) {
      out.push_back({d.name, d.units});
      continue;
    }
    FacePresetRecipe left{d.name + "-left", d.units}, right{d.name + "-right", {}},
        both{d.name, d.units};
    for (const auto& [u, w] : d.units) right.units.emplace_back(mirroredFaceUnitName(u), w);
    both.units.insert(both.units.end(), right.units.begin(), right.units.end());
    out.push_back(both);
    out.push_back(left);
    out.push_back(right);
  }
  return out;
}

}  // namespace

std::vector<FaceComponentLabel> labelFaceComponents(const PanoManModel& model, const Topology& topo,
                                                    const FaceUnitTargets& units) {
  std::vector<Rla> x;
  for (const Points& T : units.targets) x.push_back(computeRla(topo, model.shapeMean, T));
  std::vector<FaceComponentLabel> out;
  for (int k = 0; k < kModelKinds; ++k) {
    const auto& comp = model.components[static_cast<std::size_t>(k)][kGroupFace].comp;
    for (int c = 0; c < comp.cols(); ++c) {
      FaceComponentLabel l;
      l.id = std::string("beta.face.") + kModelKindNames[k] + "." + std::to_string(c);
      const double cn = comp.col(c).norm();
      for (std::size_t u = 0; u < x.size(); ++u) {
        const Eigen::VectorXd& v = k == kKindRl ? x[u].rl : x[u].ra;
        const double vn = v.norm();
        if (cn == 0 || vn == 0) continue;
        double dot = 0;
        for (Eigen::SparseMatrix<double>::InnerIterator it(comp, c); it; ++it)
          dot += it.value() * v[it.row()];
        const double s = std::abs(dot) / (cn * vn);
        if (s > l.similarity) {
          l.similarity = s;
          l.label = units.names[u];
        }
      }
      out.push_back(l);
    }
  }
  return out;
}

const std::vector<FacePresetRecipe>& facePresetRecipes() {
  static const std::vector<FacePresetRecipe> recipes = makeRecipes();
  return recipes;
}

std::vector<BetaPreset> faceExpressionPresets(const PanoManModel& model, const Topology& topo,
                                              const MakeHumanAssets& mh) {
  const Points& templateV = model.shapeMean;
  const FaceUnits units(mh);
  const Points heads = units.boneHeads(
      MhBodyMaker(mh, templateV.col(1).minCoeff()).macroVertices(MhMacroParameters{}));
  const auto& types = expressionUnitTypes();
  const auto& poses = facePoseUnitNames();
  std::vector<BetaPreset> out;
  const FaceProjector projector(model, topo);
  for (const FacePresetRecipe& r : facePresetRecipes()) {
    FaceMix mix{0, Eigen::VectorXd::Zero(static_cast<Index>(types.size())),
                Eigen::VectorXd::Zero(static_cast<Index>(poses.size())), false};
    for (const auto& [name, w] : r.units) {
      const auto t = std::find(types.begin(), types.end(), name);
      const auto p = std::find(poses.begin(), poses.end(), name);
      if (t != types.end())
        mix.units[t - types.begin()] += w;
      else if (p != poses.end())
        mix.poseUnits[p - poses.begin()] += w;
      else
        throw Error("face preset " + r.name + ": unknown unit " + name);
    }
    const ModelParams p = projector.project(units.apply(mix, templateV, heads));
    BetaPreset b{r.name, {}};
    for (int k = 0; k < kModelKinds; ++k)
      for (Index c = 0; c < p.beta[k][kGroupFace].size(); ++c)
        if (p.beta[k][kGroupFace][c] != 0)
          b.beta.emplace_back(
              std::string("beta.face.") + kModelKindNames[k] + "." + std::to_string(c),
              p.beta[k][kGroupFace][c]);
    out.push_back(std::move(b));
  }
  return out;
}

BetaId parseBetaId(const PanoManModel& model, const std::string& id) {
  std::string s = id.rfind("beta.", 0) == 0 ? id.substr(5) : id;
  const auto d1 = s.find('.'), d2 = d1 == std::string::npos ? d1 : s.find('.', d1 + 1);
  if (d1 == std::string::npos || d2 == std::string::npos)
    throw Error("'" + id + "': expected a component id such as beta.face.ra.3");
  BetaId b{-1, -1, -1};
  for (int i = 0; i < kModelGroups; ++i)
    if (s.substr(0, d1) == kModelGroupNames[i]) b.group = i;
  for (int i = 0; i < kModelKinds; ++i)
    if (s.substr(d1 + 1, d2 - d1 - 1) == kModelKindNames[i]) b.kind = i;
  const std::string index = s.substr(d2 + 1);
  if (b.group < 0 || b.kind < 0 || index.empty() || index.size() > 6 ||
      !std::all_of(index.begin(), index.end(), [](char c) { return c >= '0' && c <= '9'; }))
    throw Error("'" + id + "': expected a component id such as beta.face.ra.3");
  b.index = std::stoi(index);
  if (b.index >= model.numComponents(b.kind, b.group))
    throw Error("'" + id + "': index out of range, the model has " +
                std::to_string(model.numComponents(b.kind, b.group)) + " such components");
  return b;
}

void applyBetaPreset(const PanoManModel& model, const BetaPreset& preset, double strength,
                     ModelParams& params) {
  for (const auto& [id, w] : preset.beta) {
    const BetaId b = parseBetaId(model, id);
    params.beta[b.kind][b.group][b.index] += strength * w;
  }
}

const BetaPreset& findBetaPreset(const std::vector<BetaPreset>& presets, const std::string& name) {
  for (const BetaPreset& p : presets)
    if (p.name == name) return p;
  std::string names;
  for (const BetaPreset& p : presets) names += (names.empty() ? "" : ", ") + p.name;
  throw Error("unknown face preset '" + name + "' (" + names + ")");
}

}  // namespace panoman
