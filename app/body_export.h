#pragma once
// The CLI's exports of a model's body: MakeHuman's UVs, the skin material and the eyes when the
// model is on the template (core/rig/eyes.h), plain otherwise.

#include <optional>
#include <string>

#include "core/model/model.h"
#include "core/rig/eyes.h"
#include "core/rig/template_rig.h"

namespace panoman::app {

/// Writes V (#V by 3, the model's vertex order) with the model's triangles to `path` (.glb, .obj
/// or .ply) through writeBody.
inline void writeModelBody(const std::string& path, const Points& V, const PanoManModel& model) {
  const std::optional<BodyDressing> d = loadBodyDressing(
      defaultAssetsDir(), model.faces, model.shapeMean, model.jointRegressor, model.jointNames);
  writeBody(path, TriMesh{V, model.faces}, d ? &*d : nullptr);
}

}  // namespace panoman::app
