#pragma once
// Semantic shape controls (docs/method.md, "Semantic shape controls"): gender, age (years),
// muscle, weight and height (cm) to the shape coefficients alpha, through a map learnt from
// MakeHuman's macro population, and the height and approximate weight of a body.
//
// The map is linear in features that are products of MakeHuman's own hat weights — gender (2),
// age (4: baby, child, young, old), muscle (3), weight (3) and the height modifier (3: min,
// average, max) — so it interpolates as MakeHuman does (with the ethnic shares at 1/3 each, a
// macro body is exactly multilinear in them). It is fitted to the macro bodies at the 216 corners
// of that grid, each projected on the 10 slider components: there one feature is 1 and the rest
// 0, so the least-squares map is exact at the corners and MakeHuman's interpolation between
// them. A height in cm is met by searching the height modifier.

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "core/geometry/mesh.h"
#include "core/io/makehuman_assets.h"

namespace panoman {

struct PanoManModel;

/// 2 x 4 x 3 x 3 x 3 products of hat weights.
inline constexpr int kSemanticFeatures = 216;
/// Density (kg / m^3) for the weight estimate: the human body's, about that of water.
inline constexpr double kBodyDensity_kgm3 = 1010.0;

/// The semantic controls of a shape.
struct SemanticShape {
  double gender = 0.5;     ///< 0 female, 1 male
  double ageYears = 25;    ///< 1 to 90
  double muscle = 0.5;     ///< 0 min, 0.5 average, 1 max
  double weight = 0.5;     ///< 0 min, 0.5 average, 1 max (MakeHuman's weight, not kg)
  /// The height asked for (cm); empty: the height MakeHuman gives these values (modifier 0.5).
  std::optional<double> height_cm;
};

/// The features of macro values (gender, muscle, weight in [0, 1], age as MakeHuman's parameter
/// in [0, 1]) and a height modifier h: outside [0, 1] the height hats extrapolate linearly
/// (min = max(0, 1 - 2h), max = max(0, 2h - 1), average = 1 - min - max).
Eigen::VectorXd semanticFeatures(double gender, double age, double muscle, double weight,
                                 double heightModifier);

/// The map: the alphas (least-squares projection on the model's 10 slider components) of the
/// macro bodies at the corners of the feature grid. Returns 10 by kSemanticFeatures.
///   model  its shapeMean and shapeBasis;  mh  MakeHuman's assets
Eigen::MatrixXd learnSemanticMap(const PanoManModel& model, const MakeHumanAssets& mh);

/// Height (cm) of a rest shape: its extent along y (feet to the top of the head).
double bodyHeightCm(const Points& V);
/// Approximate weight (kg): the volume the closed surface encloses times kBodyDensity_kgm3.
double bodyWeightKg(const Points& V, const Triangles& F);

struct SemanticAlpha {
  Eigen::VectorXd alpha;        ///< 10 coefficients
  double heightModifier = 0.5;  ///< the modifier used
  double height_cm = 0;         ///< the height of the resulting rest shape
};

/// alpha of `s` with the model's semantic map. With a height, the modifier is searched in
/// [-0.5, 1.5] until the rest shape's height is within 0.05 cm of it (or the nearest end).
/// Throws Error if the model has no semantic map or a value is outside its range.
SemanticAlpha alphaFromSemantic(const PanoManModel& model, const SemanticShape& s);

/// The semantic controls nearest to `alpha` (least squares on the map's alpha over gender, age,
/// muscle, weight in their ranges and the height modifier in [-0.5, 1.5]), with height_cm the
/// height of alpha's own rest shape: what the sliders show for a shape set by other means.
/// Throws Error if the model has no semantic map.
SemanticShape semanticFromAlpha(const PanoManModel& model, const Eigen::VectorXd& alpha);

/// Parses "gender=0.2,age=40,muscle=0.5,weight=0.5,height=175" (any subset, any order; height in
/// cm, age in years). Throws Error naming `what` and the bad part.
SemanticShape parseSemanticShape(const std::string& text, const std::string& what);

}  // namespace panoman
