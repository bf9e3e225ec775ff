#pragma once
// Named expression controls (issue 18): each face component labelled by the MakeHuman unit or
// face pose unit it resembles most, and one-click expressions (smile, frown, blink, jaw open,
// brows up, ..., one per side where the expression has sides) as beta presets with a strength.
//
// A label is the unit whose RL (for an rl component) or RA (for an ra component) on the template
// has the largest |cosine| with the component's column. A preset is a mix of units and pose
// units (facePresetDefinitions) applied to the template and projected on the face components
// (projectFace, the least squares of real_expression_mean_mm): its beta at strength 1. A
// preset's beta at strength s is s times that, added to the parameters' face betas.
//
// Presets are plain lists {name, beta by component id} so that a pose library can take them
// (e.g. addBetaPresets(library, presets)); component ids are "beta.face.rl.3" / "beta.face.ra.3".

#include <string>
#include <utility>
#include <vector>

#include "core/model/face_eval.h"
#include "core/model/model.h"

namespace panoman {

struct FaceComponentLabel {
  std::string id;         ///< "beta.face.ra.3"
  std::string label;      ///< the unit it resembles most, e.g. "JawDrop", "mouth-open"
  double similarity = 0;  ///< |cosine| with that unit's RL / RA, in [0, 1]
};

/// One label per face component: the rl ones in order, then the ra ones.
std::vector<FaceComponentLabel> labelFaceComponents(const PanoManModel& model, const Topology& topo,
                                                    const FaceUnitTargets& units);

/// A preset's recipe: unit names (expression unit types of the first set, or pose units) and
/// their strengths.
struct FacePresetRecipe {
  std::string name;  ///< e.g. "smile-left", "jaw-open"
  std::vector<std::pair<std::string, double>> units;
};
/// The built-in recipes: smile, frown, blink, brows-up, brows-down, sneer, kiss, jaw-open,
/// jaw-left / -right, mouth-left / -right, cheeks-puff, squint, each side as "-left" / "-right"
/// and both sides without suffix where the expression has sides.
const std::vector<FacePresetRecipe>& facePresetRecipes();

/// A named beta vector at strength 1.
struct BetaPreset {
  std::string name;
  std::vector<std::pair<std::string, double>> beta;  ///< component id, weight (non-zero only)
};

/// The presets of `model` (of the template; `topo` its topology): each recipe applied to the
/// template and projected. Throws Error if a recipe names an unknown unit. The model's rest
/// (shapeMean) stands for the template.
std::vector<BetaPreset> faceExpressionPresets(const PanoManModel& model, const Topology& topo,
                                              const MakeHumanAssets& mh);

/// The kind, group and index of a component id "beta.GROUP.KIND.INDEX" (or "GROUP.KIND.INDEX").
/// Throws Error naming the id if it is malformed or out of range for `model`.
struct BetaId {
  int kind = 0, group = 0, index = 0;
};
BetaId parseBetaId(const PanoManModel& model, const std::string& id);

/// Adds `strength` times the preset's weights to `params`' betas.
void applyBetaPreset(const PanoManModel& model, const BetaPreset& preset, double strength,
                     ModelParams& params);

/// The preset called `name`; throws Error listing the names when there is none.
const BetaPreset& findBetaPreset(const std::vector<BetaPreset>& presets, const std::string& name);

}  // namespace panoman
