#include "core/model/shape_semantic.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <sstream>

#include "core/base/error.h"
#include "core/base/message_text.h"
#include "core/model/model.h"
#include "core/model/model_eval.h"
#include "core/rig/mh_body.h"

namespace panoman {
namespace {

/// Hat weights over breakpoints b[0..n-1] (clamped to the ends).
void hats(double x, const double* b, int n, double* w) {
  for (int i = 0; i < n; ++i) w[i] = 0;
  if (x <= b[0]) {
    w[0] = 1;
    return;
  }
  for (int i = 0; i + 1 < n; ++i)
    if (x <= b[i + 1]) {
      const double t = (x - b[i]) / (b[i + 1] - b[i]);
      w[i] = 1 - t;
      w[i + 1] = t;
      return;
    }
  w[n - 1] = 1;
}

void requireRange(double x, double lo, double hi, const char* what) {
  if (!std::isfinite(x) || x < lo || x > hi)
    throw Error(std::string("shape: ") + what + " = " + std::to_string(x) + " is outside [" +
                std::to_string(lo) + ", " + std::to_string(hi) + "]");
}

}  // namespace

Eigen::VectorXd semanticFeatures(double gender, double age, double muscle, double weight,
                                 double heightModifier) {
  const double ages[4] = {0.0, 0.1875, 0.5, 1.0}, levels[3] = {0.0, 0.5, 1.0};
  double g[2] = {1 - gender, gender}, a[4], m[3], w[3];
  hats(age, ages, 4, a);
  hats(muscle, levels, 3, m);
  hats(weight, levels, 3, w);
  const double hMin = std::max(0.0, 1 - 2 * heightModifier);
  const double hMax = std::max(0.0, 2 * heightModifier - 1);
  const double h[3] = {1 - hMin - hMax, hMin, hMax};
  Eigen::VectorXd f(kSemanticFeatures);
  int k = 0;
  for (double gi : g)
    for (double ai : a)
      for (double mi : m)
        for (double wi : w)
          for (double hi : h) f[k++] = gi * ai * mi * wi * hi;
  return f;
}

Eigen::MatrixXd learnSemanticMap(const PanoManModel& model, const MakeHumanAssets& mh) {
  // At a corner of the macro grid exactly one feature is 1, so the least-squares map through the
  // corners' bodies is their alphas, column by column, in semanticFeatures' order.
  const MhBodyMaker maker(mh, model.shapeMean.col(1).minCoeff());
  const double ages[4] = {0.0, 0.1875, 0.5, 1.0}, levels[3] = {0.0, 0.5, 1.0};
  const double heights[3] = {0.5, 0.0, 1.0};  // average, min, max
  Eigen::MatrixXd map(kModelShapeComponents, kSemanticFeatures);
  int k = 0;
  for (double g : {0.0, 1.0})
    for (double a : ages)
      for (double m : levels)
        for (double w : levels)
          for (double h : heights) {
            MhMacroParameters p;
            p.gender = g;
            p.age = a;
            p.muscle = m;
            p.weight = w;
            p.height = h;
            map.col(k++) = fitAlpha(model, MhBodyMaker::body(maker.macroVertices(p)));
          }
  return map;
}

double bodyHeightCm(const Points& V) { return 100.0 * (V.col(1).maxCoeff() - V.col(1).minCoeff()); }

double bodyWeightKg(const Points& V, const Triangles& F) {
  double volume = 0;
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const Eigen::Vector3d a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
    volume += a.dot(b.cross(c)) / 6.0;
  }
  return kBodyDensity_kgm3 * std::abs(volume);
}

SemanticAlpha alphaFromSemantic(const PanoManModel& model, const SemanticShape& s) {
  if (model.semanticMap.rows() != kModelShapeComponents)
    throw Error("shape: the model has no semantic shape map; rebuild it with `panoman build-model`");
  requireRange(s.gender, 0, 1, "gender");
  requireRange(s.ageYears, 1, 90, "age (years)");
  requireRange(s.muscle, 0, 1, "muscle");
  requireRange(s.weight, 0, 1, "weight");
  const double age = mhAgeFromYears(s.ageYears);
  auto at = [&](double h) {
    SemanticAlpha r;
    r.heightModifier = h;
    r.alpha = model.semanticMap * semanticFeatures(s.gender, age, s.muscle, s.weight, h);
    r.height_cm = bodyHeightCm(modelRestShape(model, r.alpha));
    return r;
  };
  if (!s.height_cm) return at(0.5);
  requireRange(*s.height_cm, 30, 250, "height (cm)");
  // The height grows with the modifier, though a learnt map need not be monotone everywhere:
  // scan [-0.5, 1.5] outwards from 0.5 for the first step that brackets the height, then refine
  // it by secant steps kept inside the bracket.
  const double target = *s.height_cm;
  std::vector<SemanticAlpha> grid;
  for (int k = 0; k <= 20; ++k) grid.push_back(at(-0.5 + 0.1 * k));
  int bracket = -1;
  for (int d = 0; d < 10 && bracket < 0; ++d)
    for (const int k : {10 + d, 9 - d}) {  // steps [k, k + 1] nearest the middle first
      if (k < 0 || k >= 20) continue;
      const double a = grid[k].height_cm - target, b = grid[k + 1].height_cm - target;
      if (a * b <= 0) {
        bracket = k;
        break;
      }
    }
  if (bracket < 0) {  // out of reach: the nearest height the modifier gives
    std::size_t best = 0;
    for (std::size_t k = 1; k < grid.size(); ++k)
      if (std::abs(grid[k].height_cm - target) < std::abs(grid[best].height_cm - target)) best = k;
    return grid[best];
  }
  SemanticAlpha lo = grid[bracket], hi = grid[bracket + 1];
  if (lo.height_cm > hi.height_cm) std::swap(lo, hi);
  for (int it = 0; it < 60; ++it) {
    if (std::abs(lo.height_cm - target) < 0.05) return lo;
    if (std::abs(hi.height_cm - target) < 0.05) return hi;
    const double span = hi.height_cm - lo.height_cm;
    double h = lo.heightModifier +
               (target - lo.height_cm) * (hi.heightModifier - lo.heightModifier) / span;
    const double a = std::min(lo.heightModifier, hi.heightModifier);
    const double b = std::max(lo.heightModifier, hi.heightModifier);
    if (!(h > a && h < b) || it % 3 == 2) h = 0.5 * (a + b);  // keep the bracket shrinking
    SemanticAlpha mid = at(h);
    (mid.height_cm < target ? lo : hi) = std::move(mid);
  }
  return std::abs(lo.height_cm - target) < std::abs(hi.height_cm - target) ? lo : hi;
}

SemanticShape semanticFromAlpha(const PanoManModel& model, const Eigen::VectorXd& alpha) {
  if (model.semanticMap.rows() != kModelShapeComponents)
    throw Error("shape: the model has no semantic shape map; rebuild it with `panoman build-model`");
  Eigen::VectorXd target = Eigen::VectorXd::Zero(kModelShapeComponents);
  target.head(std::min<Eigen::Index>(alpha.size(), kModelShapeComponents)) =
      alpha.head(std::min<Eigen::Index>(alpha.size(), kModelShapeComponents));
  const double lo[5] = {0, 0, 0, 0, -0.5}, hi[5] = {1, 1, 1, 1, 1.5};
  auto residual = [&](const Eigen::Matrix<double, 5, 1>& x) -> Eigen::VectorXd {
    return model.semanticMap * semanticFeatures(x[0], x[1], x[2], x[3], x[4]) - target;
  };
  Eigen::Matrix<double, 5, 1> x = Eigen::Matrix<double, 5, 1>::Constant(0.5);
  double cost = residual(x).squaredNorm(), damping = 1e-3;
  // Projected Levenberg-Marquardt with central differences (the features are piecewise
  // multilinear, so the Jacobian changes only at the breakpoints).
  for (int it = 0; it < 60; ++it) {
    Eigen::Matrix<double, Eigen::Dynamic, 5> J(kModelShapeComponents, 5);
    for (int k = 0; k < 5; ++k) {
      Eigen::Matrix<double, 5, 1> a = x, b = x;
      const double h = 1e-5;
      a[k] = std::max(lo[k], x[k] - h);
      b[k] = std::min(hi[k], x[k] + h);
      J.col(k) = (residual(b) - residual(a)) / (b[k] - a[k]);
    }
    const Eigen::VectorXd r = residual(x);
    Eigen::Matrix<double, 5, 5> N = J.transpose() * J;
    N.diagonal().array() += damping * (N.diagonal().array() + 1e-12);
    Eigen::Matrix<double, 5, 1> next = x - N.ldlt().solve(J.transpose() * r);
    for (int k = 0; k < 5; ++k) next[k] = std::clamp(next[k], lo[k], hi[k]);
    const double c = residual(next).squaredNorm();
    if (c < cost) {
      const bool small = (next - x).norm() < 1e-9;
      x = next;
      cost = c;
      damping = std::max(1e-9, damping / 3);
      if (small) break;
    } else {
      damping *= 4;
      if (damping > 1e8) break;
    }
  }
  SemanticShape s;
  s.gender = x[0];
  s.ageYears = mhAgeYears(x[1]);
  s.muscle = x[2];
  s.weight = x[3];
  s.height_cm = bodyHeightCm(modelRestShape(model, target));
  return s;
}

SemanticShape parseSemanticShape(const std::string& text, const std::string& what) {
  SemanticShape s;
  std::stringstream in(text);
  std::string part;
  while (std::getline(in, part, ',')) {
    const auto eq = part.find('=');
    const std::string key = part.substr(0, eq);
    double value = 0;
    std::size_t used = 0;
    bool ok = eq != std::string::npos && eq + 1 < part.size();
    if (ok) {
      try {
        value = std::stod(part.substr(eq + 1), &used);
      } catch (const std::exception&) {
        ok = false;
      }
      ok = ok && used == part.size() - eq - 1 && std::isfinite(value);
    }
    if (!ok)
      throw Error(what + ": '" + messageText(part) + "' is not NAME=NUMBER (gender, age, muscle, "
                  "weight, height)");
    if (key == "gender") s.gender = value;
    else if (key == "age") s.ageYears = value;
    else if (key == "muscle") s.muscle = value;
    else if (key == "weight") s.weight = value;
    else if (key == "height") s.height_cm = value;
    else
      throw Error(what + ": unknown control '" + messageText(key) +
                  "' (gender, age, muscle, weight, height)");
  }
  return s;
}

}  // namespace panoman
