#include "core/model/face_eval.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <nlohmann/json.hpp>

#include "core/base/error.h"
#include "core/geometry/rla.h"
#include "core/rig/mh_body.h"

namespace panoman {
namespace {

using Eigen::Index;

FaceUnitSummary summarise(const std::vector<const FaceUnitError*>& list) {
  FaceUnitSummary s;
  double err = 0, disp = 0;
  for (const FaceUnitError* u : list) {
    err += u->errorMm;
    disp += u->displacementMm;
  }
  s.units = static_cast<int>(list.size());
  if (s.units == 0) return s;
  s.meanMm = err / s.units;
  s.displacementMm = disp / s.units;
  s.relative = disp > 0 ? err / disp : 0.0;
  return s;
}

nlohmann::json summaryJson(const FaceUnitSummary& s) {
  return {{"units", s.units},
          {"mean_mm", s.meanMm},
          {"displacement_mm", s.displacementMm},
          {"relative", s.relative}};
}

double neckY(const PanoManModel& model) {
  const auto it = std::find(model.jointNames.begin(), model.jointNames.end(), "neck");
  if (it == model.jointNames.end()) throw Error("face locality: the model has no neck joint");
  const Index j = it - model.jointNames.begin();
  return (model.jointRegressor.row(j) * model.shapeMean)(0, 1);
}

}  // namespace

ModelParams projectFace(const PanoManModel& model, const Topology& topo, const Points& target) {
  return FaceProjector(model, topo).project(target);
}

FaceProjector::FaceProjector(const PanoManModel& model, const Topology& topo)
    : model_(model), topo_(topo) {
  for (int k = 0; k < kModelKinds; ++k) {
    const auto& comp = model.components[static_cast<std::size_t>(k)][kGroupFace].comp;
    if (comp.cols() == 0) continue;
    // The least squares of splocWeights: W = (M^T M)^+ M^T x, the same decomposition.
    normal_[static_cast<std::size_t>(k)].emplace(Eigen::MatrixXd(comp.transpose() * comp));
  }
}

ModelParams FaceProjector::project(const Points& target) const {
  const Rla r = computeRla(topo_, model_.shapeMean, target);
  ModelParams p = neutralParams(model_);
  const Eigen::VectorXd* x[kModelKinds] = {&r.rl, &r.ra};
  for (int k = 0; k < kModelKinds; ++k) {
    const auto& normal = normal_[static_cast<std::size_t>(k)];
    if (!normal) continue;
    const auto& comp = model_.components[static_cast<std::size_t>(k)][kGroupFace].comp;
    const Eigen::VectorXd xc = comp.transpose() * *x[k];
    p.beta[k][kGroupFace] = normal->solve(xc);
  }
  return p;
}

Points alignedOn(const Points& A, const Points& B, const std::vector<char>& on) {
  std::vector<Index> rows;
  for (Index v = 0; v < A.rows(); ++v)
    if (on.empty() || on[static_cast<std::size_t>(v)]) rows.push_back(v);
  if (rows.size() < 3) return A;
  Eigen::Matrix3Xd src(3, static_cast<Index>(rows.size())), dst(3, static_cast<Index>(rows.size()));
  for (std::size_t i = 0; i < rows.size(); ++i) {
    src.col(static_cast<Index>(i)) = A.row(rows[i]).transpose();
    dst.col(static_cast<Index>(i)) = B.row(rows[i]).transpose();
  }
  const Eigen::Matrix4d T = Eigen::umeyama(src, dst, false);
  Points out(A.rows(), 3);
  out = (A * T.topLeftCorner<3, 3>().transpose()).rowwise() + T.topRightCorner<3, 1>().transpose();
  return out;
}

FaceUnitTargets faceUnitTargets(const Points& templateV, const MakeHumanAssets& mh) {
  const FaceUnits units(mh);
  FaceUnitTargets t;
  for (int s = 0; s < static_cast<int>(expressionUnitSets().size()); ++s)
    for (int u = 0; u < static_cast<int>(expressionUnitTypes().size()); ++u) {
      t.names.push_back(expressionUnitTypes()[static_cast<std::size_t>(u)]);
      t.sets.push_back(expressionUnitSets()[static_cast<std::size_t>(s)]);
      t.targets.push_back(templateV + units.unitDisplacement(s, u));
    }
  // The pose units about the default human's bones (the template is MakeHuman's default human).
  const MhBodyMaker maker(mh, templateV.col(1).minCoeff());
  const Points heads = units.boneHeads(maker.macroVertices(MhMacroParameters{}));
  const int np = static_cast<int>(facePoseUnitNames().size());
  for (int p = 0; p < np; ++p) {
    Eigen::VectorXd w = Eigen::VectorXd::Zero(np);
    w[p] = 1.0;
    Points V = units.posed(w, templateV, heads);
    if ((V - templateV).rowwise().norm().maxCoeff() <= kFaceMovedVertex_m) continue;
    t.names.push_back(facePoseUnitNames()[static_cast<std::size_t>(p)]);
    t.sets.push_back("pose");
    t.targets.push_back(std::move(V));
  }
  return t;
}

RealExpressionReport evaluateRealExpressions(const PanoManModel& model, const TemplateRig& rig,
                                             const MakeHumanAssets& mh,
                                             const std::vector<std::string>& heldOut, bool quick) {
  const auto start = std::chrono::steady_clock::now();
  if (model.numVertices() != rig.mesh.V.rows() || model.faces != rig.mesh.F)
    throw Error("real expressions: the model's mesh is not the template's");
  RealExpressionReport rep;
  for (const std::string& h : heldOut) {
    rep.heldOutNames.push_back(h);
    const std::string m = mirroredFaceUnitName(h);
    if (m != h) rep.heldOutNames.push_back(m);
  }
  auto isHeld = [&](const std::string& n) {
    return std::find(rep.heldOutNames.begin(), rep.heldOutNames.end(), n) != rep.heldOutNames.end();
  };
  const FaceUnitTargets targets = faceUnitTargets(rig.mesh.V, mh);
  ModelEvaluator evaluator(model);
  const Points neutral = evaluator.evaluate(neutralParams(model));
  const double below = neckY(model) - kFaceLocalityBelowNeck_m;
  std::vector<char> low(static_cast<std::size_t>(neutral.rows()), 0);
  for (Index v = 0; v < neutral.rows(); ++v)
    low[static_cast<std::size_t>(v)] = model.shapeMean(v, 1) < below;
  // The largest move of a vertex far below the neck when V is aligned to the neutral there.
  auto bodyMove = [&](const Points& V) {
    const Points A = alignedOn(V, neutral, low);
    double worst = 0;
    for (Index v = 0; v < A.rows(); ++v)
      if (low[static_cast<std::size_t>(v)])
        worst = std::max(worst, (A.row(v) - neutral.row(v)).norm());
    return worst;
  };
  for (std::size_t i = 0; i < targets.targets.size(); ++i) {
    if (quick && targets.sets[i] != expressionUnitSets()[0]) continue;
    const Points& T = targets.targets[i];
    const Eigen::VectorXd d = (T - rig.mesh.V).rowwise().norm();
    std::vector<char> still(static_cast<std::size_t>(d.size()));
    FaceUnitError e;
    e.name = targets.names[i];
    e.set = targets.sets[i];
    e.heldOut = isHeld(e.name);
    for (Index v = 0; v < d.size(); ++v) {
      still[static_cast<std::size_t>(v)] = d[v] <= kFaceMovedVertex_m;
      if (!still[static_cast<std::size_t>(v)]) {
        ++e.moved;
        e.displacementMm += 1e3 * d[v];
      }
    }
    const Points& reproduced = evaluator.evaluate(projectFace(model, rig.topo, T));
    rep.localityUnitsMaxMm = std::max(rep.localityUnitsMaxMm, 1e3 * bodyMove(reproduced));
    const Points V = alignedOn(reproduced, T, still);
    const Eigen::VectorXd err = (V - T).rowwise().norm();
    for (Index v = 0; v < d.size(); ++v)
      if (!still[static_cast<std::size_t>(v)]) e.errorMm += 1e3 * err[v];
    if (e.moved > 0) {
      e.displacementMm /= e.moved;
      e.errorMm /= e.moved;
    }
    (e.set == "pose" ? rep.poseUnits : rep.units).push_back(e);
  }
  std::vector<const FaceUnitError*> all, held, seen, poses;
  for (const auto& u : rep.units) {
    all.push_back(&u);
    (u.heldOut ? held : seen).push_back(&u);
  }
  for (const auto& u : rep.poseUnits) {
    poses.push_back(&u);
    if (u.heldOut) held.push_back(&u);
  }
  rep.given = summarise(all);
  rep.heldOut = summarise(held);
  rep.seen = summarise(seen);
  rep.poses = summarise(poses);

  // Locality: every face component at weight 1 against the neutral, aligned on the body below.
  for (int k = 0; k < kModelKinds; ++k)
    for (int c = 0; c < model.numComponents(k, kGroupFace); ++c) {
      ModelParams p = neutralParams(model);
      p.beta[k][kGroupFace][c] += 1.0;
      const double worst = bodyMove(evaluator.evaluate(p));
      if (1e3 * worst > rep.localityMaxMm) {
        rep.localityMaxMm = 1e3 * worst;
        rep.localityWorst =
            std::string("beta.face.") + kModelKindNames[k] + "." + std::to_string(c);
      }
      if (worst > kFaceLocalityLimit_m) ++rep.localityOver;
    }
  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return rep;
}

nlohmann::json toJson(const RealExpressionReport& r) {
  nlohmann::json units = nlohmann::json::array();
  for (const auto* list : {&r.units, &r.poseUnits})
    for (const FaceUnitError& u : *list)
      units.push_back({{"name", u.name},
                       {"set", u.set},
                       {"held_out", u.heldOut},
                       {"moved_vertices", u.moved},
                       {"displacement_mm", u.displacementMm},
                       {"error_mm", u.errorMm}});
  nlohmann::json j = {{"real_expression_mean_mm", r.given.meanMm},
                      {"real_expression_relative", r.given.relative},
                      {"face_pose_unit_mean_mm", r.poses.meanMm},
                      {"face_pose_unit_relative", r.poses.relative},
                      {"face_locality_max_mm", r.localityMaxMm},
                      {"face_locality_units_max_mm", r.localityUnitsMaxMm},
                      {"real_expressions",
                       {{"given", summaryJson(r.given)},
                        {"seen", summaryJson(r.seen)},
                        {"held_out", summaryJson(r.heldOut)},
                        {"held_out_names", r.heldOutNames},
                        {"pose_units", summaryJson(r.poses)},
                        {"locality_worst_component", r.localityWorst},
                        {"locality_components_over_0_5_mm", r.localityOver},
                        {"locality_units_max_mm", r.localityUnitsMaxMm},
                        {"seconds", r.seconds},
                        {"units", units}}}};
  if (!r.heldOutNames.empty()) {
    j["real_expression_held_out_mean_mm"] = r.heldOut.meanMm;
    j["real_expression_held_out_relative"] = r.heldOut.relative;
  }
  return j;
}

}  // namespace panoman
