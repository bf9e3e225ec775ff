#pragma once
// The editor's state, in one struct (STYLE.md item 5), and the functions that change it. GL
// objects live in render::Renderer; ImGui panels are functions taking the state and returning
// whether the document changed.
#include <chrono>
#include <exception>
#include <functional>
#include <future>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "app/editor/editor_doc.h"
#include "app/editor/mesh_worker.h"
#include "app/editor/session_file.h"
#include "app/editor/timeline.h"
#include "core/io/mesh_image.h"
#include "core/model/component_names.h"
#include "core/model/face_labels.h"
#include "core/model/model.h"
#include "core/model/shape_semantic.h"
#include "core/rig/eyes.h"
#include "core/rig/joint_angles.h"
#include "core/rig/template_rig.h"
#include "core/solve/ik_handle.h"
#include "core/solve/pose_library.h"
#include "core/solve/pose_mirror.h"
#include "render/camera.h"

namespace panoman::editor {

/// The body's sRGB colour where no colour map applies (also the shader's base colour).
inline constexpr float kBodyColour[3] = {0.78f, 0.74f, 0.70f};

/// A component of the model: kind (rl / ra), group (body / face / hand), index.
struct ComponentRef {
  int kind = 0, group = 0, index = 0;
  bool operator==(const ComponentRef&) const = default;
};
std::string componentName(const ComponentRef& c);  ///< "body.rl.3"
/// Parses "body.rl.3" (or "beta.body.rl.3") for `model`; throws Error naming it.
ComponentRef parseComponent(const std::string& name, const PanoManModel& model);

/// Per-vertex magnitude of a component: for each vertex the largest |value| over its edges
/// (edge values carried to vertices), #V entries; and the counts the inspector shows.
struct ComponentMap {
  Eigen::VectorXd vertexMagnitude;
  double maxAbs = 0;        ///< largest |value| over the component's edges
  /// The top of the colour scale: the 95th percentile of the support's vertex magnitudes (a
  /// few large entries would otherwise leave the rest of the support in the darkest colour);
  /// larger magnitudes take the top colour.
  double scaleTop = 0;
  int nonzeros = 0;         ///< stored entries (edges)
  int supportVertices = 0;  ///< vertices touched by a non-zero edge
};
ComponentMap componentMap(const PanoManModel& model, const ComponentRef& c);

struct FrameTimes {
  double fps = 0;             ///< frames per second over the last second
  double eval_ms = 0;         ///< last model evaluation
  double solve_ms = 0;        ///< last solver call
};

struct EditorState {
  // The model and its worker (null when no model is loaded: the dialog says why).
  std::string modelPath;
  std::unique_ptr<PanoManModel> model;
  /// UVs and eyes of the model's exports and view; none for a model not on the template.
  std::optional<BodyDressing> dressing;
  std::unique_ptr<MeshWorker> worker;
  std::string modelError;  ///< why there is no model (shown as a dialog)

  // The document.
  EditorDoc doc;
  UndoStack history;
  bool docDirty = false;   ///< doc changed since the last submit
  bool refineNext = false; ///< the next submit asks for refinement (a handle was dropped)
  std::uint64_t lastSubmitted = 0;  ///< id of the last request sent to the worker

  // The semantic shape controls (gender, age, muscle, weight, height), kept in step with alpha:
  // read back from alpha whenever alpha changes by other means (semanticFromAlpha).
  SemanticShape semantic;
  Eigen::VectorXd semanticAlpha;  ///< the alpha `semantic` belongs to
  double bodyHeight_cm = 0, bodyWeight_kg = 0;  ///< of the current body's rest shape

  // What is drawn.
  Points V, N;             ///< current mesh and normals
  bool meshDirty = false;  ///< V / N changed since the last upload
  std::uint64_t shownRequest = 0;
  double groundY_m = 0;
  render::OrbitCamera camera;
  bool wireframe = false, grid = true;

  // Component inspector and slider hover.
  bool inspectorOn = false;
  bool openInspector = false;  ///< open the inspector's panel on the next frame
  ComponentRef inspected;
  std::optional<ComponentRef> hovered;  ///< the slider under the mouse this frame
  std::optional<ComponentRef> coloured; ///< what the uploaded colours show
  ComponentMap coloursMap;
  VertexColours colours;
  bool coloursDirty = false;

  // Named expression controls (core/model/face_labels.h), for a model of the template: each face
  // component's label (faceLabels[kind][index], shown beside its id) and the one-click presets.
  // They are computed on a thread of their own when a model opens (MakeHuman's assets take a
  // second or two to read) and taken in by takeFaceControls.
  std::vector<std::string> faceLabels[kModelKinds];
  // Body and hand components' names (core/model/component_names.h), "left elbow · bend" per
  // kind, group and index, once the rig is loaded (takePosing); empty before. sortByRegion: the
  // pose panel lists the sliders by region.
  std::vector<std::string> componentNames[kModelKinds][kModelGroups];
  bool sortByRegion = false;
  std::vector<BetaPreset> facePresets;
  struct FaceControls {
    std::vector<std::string> labels[kModelKinds];
    std::vector<BetaPreset> presets;
    std::string error;
  };
  std::future<FaceControls> faceControls;
  int facePreset = 0;
  double facePresetStrength = 1.0;

  // Handles.
  int activeHandle = -1;       ///< selected / dragged handle (index into doc.handles)
  bool draggingHandle = false;
  glm::dvec3 dragAnchor{0.0};  ///< the dragged handle's target when the drag began
  bool keepFeet = true;        ///< pin the soles while handles pull (unless a handle is near)
  std::vector<int> footCandidates;

  // Panels.
  std::string filter;
  std::string sessionPath = "pose.json", exportPath = "posed.glb", morphPath = "morphs.glb";
  std::string morphComponents;  ///< comma-separated component names for the morph export
  std::vector<std::string> morphPoses;
  std::string status;           ///< last message in the status line
  std::string errorDialog;      ///< non-empty: a modal dialog shows it
  std::string warning;          ///< the worker's last error, shown in the overlay until a good mesh

  // Autosave (issue 7): the session is written to autosavePath (atomically) at most every
  // autosaveInterval_s seconds while it differs from what was last written; a clean exit removes
  // the file, so one found at start-up is from a session that ended unexpectedly.
  std::string autosavePath;  ///< "" : no autosave
  double autosaveInterval_s = 60.0;
  double lastAutosave_s = 0.0;
  std::optional<EditorDoc> autosavedDoc;  ///< what the file holds
  std::optional<SessionFile> restoreOffer;  ///< a leftover autosave the dialog offers to restore

  FrameTimes times;
  /// The window (framebuffer) and the 3D viewport in it: right of the panel, full height.
  /// Viewport pixels count from its own left edge (window x - viewport_x) and the top.
  int window_w = 1, window_h = 1;
  int viewport_x = 0, viewport_w = 1, viewport_h = 1;

  // Posing by joints (issue 19; app/editor/posing.h). The skeleton is the model's joints with
  // their rest on the mean shape; its frames and limits are the ones the sliders clamp to.
  Joints skeleton;  ///< empty names: the model has no skeleton to pose
  std::vector<JointAxes> jointLimits;
  std::vector<int> jointMirror;  ///< per joint its left / right partner (itself on the midline)
  Points skeletonJoints;         ///< #J by 3 where the skeleton is drawn (m)
  bool skeletonOn = true, skeletonXray = true;  ///< shown; drawn through the body (key X)
  bool symmetric = false;                       ///< an edit of a left / right joint applies to both
  int selectedJoint = -1;
  bool draggingJoint = false;  ///< a joint slider is held
  /// IK handles (core/solve/ik_handle.h), drawn on the hands, feet, head and pelvis: drag one and
  /// its chain follows; with keepFeet the feet stay planted. ikJoints is the skeleton of the
  /// current identity (its rest joints on B_S(alpha)), the one the worker poses.
  std::vector<IkHandle> ikHandles;
  bool ikOn = true;  ///< the handles shown and draggable
  int activeIk = -1;
  bool draggingIk = false;
  glm::dvec3 ikAnchor{0.0};  ///< the dragged handle's joint when the drag began
  glm::dvec3 ikGrab{0.0};    ///< the joint minus the mouse's point in the drag plane, at grab
  IkHandlePose ikStart;      ///< the pose when the drag began (each step solves from it)
  Joints ikJoints;
  std::vector<JointAxes> ikAxes;  ///< ikJoints' frames and limits
  /// The rotation gizmo of the selected joint (posing.h jointGizmo): the ring dragged (0 x, 1 y,
  /// 2 z; -1 none), the mouse's last angle about the joint on screen and the drag's sign.
  int gizmoRing = -1;
  bool draggingGizmo = false;
  double gizmoLastAngle = 0, gizmoSign = 1;
  Eigen::VectorXd ikJointsAlpha;  ///< the alpha ikJoints was made for
  struct PosingAssets {
    std::shared_ptr<const TemplateRig> rig;
    PoseLibrary library;
    std::vector<ComponentName> names;  ///< of the body and hand components
    std::string error;
  };
  std::future<PosingAssets> posingAssets;
  std::shared_ptr<const TemplateRig> rig;        ///< null until loaded: joint edits wait for it
  std::shared_ptr<const BetaMirror> betaMirror;  ///< built on the first mirror of a beta pose
  PoseLibrary poseLibrary;
  std::string poseFolder;  ///< user poses (userPoseFolder())
  int libraryPreset = 0;
  double libraryAmount = 1.0;
  std::string newPoseName = "my pose";
  /// Scroll the panel to the Joints (1) or Pose library (2) section on the next frame (a joint
  /// selected, a preset applied by a script), as openInspector does for the inspector.
  int showPosing = 0;
  /// The timeline (issue 20): a clip's or the keyframes' frames, keyframes, their exports. Last,
  /// so that it is destroyed first (its player's thread uses the model).
  TimelineState timeline;
};

/// Loads the model at `path` into `s` (worker started, camera framed, history reset) or sets
/// s.modelError with the command that builds it. Never throws.
void openModel(EditorState& s, const std::string& path, std::function<void()> notify = {});

/// Sends the document to the worker if it changed (with the feet anchors).
void submitIfDirty(EditorState& s);
/// Takes the worker's newest result into s.V / s.N. Returns whether one arrived.
bool takeResult(EditorState& s);
/// Takes the face labels and presets in once they are computed; `wait`: blocks until then.
/// Returns whether they arrived in this call.
bool takeFaceControls(EditorState& s, bool wait = false);
/// Marks a document change (an edit in progress: the worker may draft); commit() ends the
/// edit: records it as an undo step and asks the worker for the finished mesh.
void changed(EditorState& s);
void commit(EditorState& s);
bool undo(EditorState& s);
bool redo(EditorState& s);

/// Handle edits (each one undo step).
void pinVertex(EditorState& s, int vertex);
void removeHandle(EditorState& s, int index);
void clearHandles(EditorState& s);
/// Starts, continues and ends a drag of handle `index` following pixel (x, y).
void beginHandleDrag(EditorState& s, int index);
void dragHandleTo(EditorState& s, const Eigen::Vector3d& target);
void endHandleDrag(EditorState& s);
/// Width of the side panel (pixels).
inline constexpr int kPanelWidth = 380;
/// Sets the window size and the viewport right of the panel (the whole window without model).
void setWindowSize(EditorState& s, int width_px, int height_px);

/// The vertex under pixel (x, y) of the viewport, or -1.
int pickVertex(const EditorState& s, double x_px, double y_px);

/// Parameter edits.
/// Brings s.semantic, bodyHeight_cm and bodyWeight_kg in step with doc.params.alpha when alpha
/// changed since they were computed (no-op for a model without a semantic map).
void syncSemantic(EditorState& s);
/// Sets alpha from s.semantic (alphaFromSemantic) and marks the document changed.
void applySemantic(EditorState& s);
void resetParams(EditorState& s, const std::string& which);  ///< all, shape, body, face, hand
/// The label of a component beside its id: "body.rl.3" or "face.ra.3 JawDrop".
std::string componentLabel(const EditorState& s, const ComponentRef& c);
/// Sets the face betas to the neutral plus s.facePresets[index] at `strength` (one undo step).
/// Throws Error when there is no such preset.
void applyFacePreset(EditorState& s, int index, double strength);
void randomShape(EditorState& s, std::uint64_t seed);

void frameAll(EditorState& s);

/// Exports the current mesh (.glb with normals, or .obj). Throws Error naming the file.
void exportMesh(const EditorState& s, const std::string& path);
/// Exports the rest mesh (current alpha, neutral beta) with morph targets: each component set
/// to 1 and each pose file's parameters. Throws Error naming the file or entry.
void exportMorphs(const EditorState& s, const std::string& path,
                  const std::vector<std::string>& components,
                  const std::vector<std::string>& poseFiles);
void saveSessionFile(const EditorState& s, const std::string& path);
void loadSessionFile(EditorState& s, const std::string& path);

/// Where the editor autosaves: $PANOMAN_AUTOSAVE, else $XDG_STATE_HOME/panoman/autosave.json,
/// else ~/.local/state/panoman/autosave.json ("" when none of these can be formed).
std::string defaultAutosavePath();
/// Writes the autosave when it is due (now_s - lastAutosave_s >= interval) and the document
/// differs from the last one written. Returns whether it wrote. A failed write goes to the
/// status line (the session goes on).
bool autosaveIfDue(EditorState& s, double now_s);
/// A clean exit: removes the autosave file.
void removeAutosave(const EditorState& s);
/// Looks for a leftover autosave for the loaded model and sets s.restoreOffer; one that does not
/// load (damaged, another model) is left alone and reported in the status line.
void findAutosave(EditorState& s);
/// Restores the offered autosave (one undo step) or discards it (removes the file).
void acceptRestore(EditorState& s, bool restore);

/// Recomputes the colour map when the inspected / hovered component changed.
void updateColours(EditorState& s);

/// Runs `f` for a panel's button, turning an Error (or any exception) into the error dialog.
template <class F>
void guarded(EditorState& s, F&& f) {
  try {
    f();
  } catch (const std::exception& e) {
    s.errorDialog = e.what();
  }
}

/// The ImGui panels; return whether the document changed (for the caller's submit).
void drawPanels(EditorState& s);
/// Mouse and keyboard on the viewport (ignored while ImGui wants them).
void handleViewportInput(EditorState& s);

}  // namespace panoman::editor
