#pragma once
// The editor's posing panels (issue 19), ImGui: "Joints" (the selected joint's three angles
// within its limits, reset, mirroring, the symmetric toggle, the skeleton's display) and "Pose
// library" (built-in and user poses: apply, blend, save the current pose). The logic is in
// app/editor/posing.h; these only draw and call it.
#include "app/editor/editor_app.h"

namespace panoman::editor {

void jointsPanel(EditorState& s);
void poseLibraryPanel(EditorState& s);
/// A click at viewport pixel (x, y): selects the joint drawn there, or with `onBody` (Alt + click)
/// the bone under the cursor when no joint is (pickBone). Returns whether it did (the click is
/// then not an orbit or a pin).
bool clickSkeleton(EditorState& s, double x_px, double y_px, bool onBody = false);

}  // namespace panoman::editor
