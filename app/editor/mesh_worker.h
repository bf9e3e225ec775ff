#pragma once
// The editor's computing thread, GL-free: turns the document (parameters and handles) into the
// mesh to draw, off the UI thread, so the viewport keeps drawing while the model evaluates
// (Eq. 3-5, 13-15 ms on the built-in model in `bench`, about twice that beside the renderer)
// or the shell solver runs.
//
// Protocol: the UI submits the latest request whenever the document changes (a newer request
// replaces one not yet started); the worker evaluates g(alpha, beta) when the parameters changed
// and, when there are handles, runs a DragSession (core/solve/drag_session.h) on that guidance with
// every handle as a moving handle at its target and the anchors pinned: update() steps of at
// most `stepBudget_ms` each, publishing the mesh after each, until the solver converges or
// `maxUpdates` steps have run; then, if the request asks for it (the mouse was released),
// DragSession::refine. The UI takes the newest result once per frame.
//
// A document with joint angles is posed by them instead (core/solve/joint_pose.h, issue 19): a
// request without `refine` (a joint being dragged) takes the draft (the theta -> beta MLP, then
// g), the one with `refine` (released) the robust beta fit to the rig-posed rest, then g; the
// result carries the posed skeleton's joints. Handles do not act on a pose by joints.
//
// While a slider or joint moves (a request without `refine`), g's frame solve is capped
// (draftReconstructorOptions, core/model/model.h: `panoman bench` reports its time and how far
// the draft is from the converged mesh); the request sent when the control is released
// (`refine`) evaluates to g's full tolerance.
//
// A request whose evaluation or solve fails (non-finite parameters, a non-finite mesh, or an
// evaluation that folds more than kFitMaxFolds of the triangles against the rest shape,
// core/geometry/mesh_measure.h) publishes an error and the last good mesh: the editor never draws
// NaN or a crumpled body. (The drag session itself never folds a hinge, core/solve/drag_session.h.)
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "app/editor/editor_doc.h"
#include "core/model/model.h"
#include "core/rig/template_rig.h"
#include "core/solve/drag_session.h"

namespace panoman::editor {

struct MeshRequest {
  EditorDoc doc;
  std::vector<int> anchors;  ///< vertices held where they are (none of them a handle's vertex)
  /// The edit ended (slider or mouse released): evaluate g to full tolerance, and refine the
  /// drag after its updates converge.
  bool refine = false;
  std::uint64_t id = 0;      ///< set by submit()
};

struct MeshResult {
  Points V, N;                ///< #V by 3 positions (m) and unit vertex normals
  std::uint64_t id = 0;       ///< the request answered
  bool final = false;         ///< nothing more will come for this request
  bool solved = false;        ///< V comes from the shell solver (there are handles)
  double eval_ms = 0;         ///< model evaluation of this request (0 if the parameters held)
  bool draft = false;         ///< V comes from a draft evaluation (see the header comment)
  double solve_ms = 0;        ///< the last solver call (DragSession update or refine)
  int solverIterations = 0;   ///< accepted steps of the last solver call
  std::string error;          ///< non-empty: the request failed; V is the last good mesh
  /// Posed by joints (the document has joint angles): where the rotations put the skeleton's
  /// joints (#J by 3, JointPoseResult::joints); empty otherwise.
  Points joints;
};

class MeshWorker {
 public:
  /// `model` must outlive the worker. `notify` (may be empty) is called from the worker thread
  /// after each published result (the editor wakes its event loop with it).
  explicit MeshWorker(const PanoManModel& model, std::function<void()> notify = {},
                      double stepBudget_ms = 24.0, int maxUpdates = 400);
  ~MeshWorker();
  MeshWorker(const MeshWorker&) = delete;
  MeshWorker& operator=(const MeshWorker&) = delete;

  /// Queues `request` (replacing a queued one) and returns its id.
  std::uint64_t submit(MeshRequest request);
  /// The newest result not taken yet.
  std::optional<MeshResult> take();
  /// Whether the last submitted request has its final result published.
  bool idle() const;
  /// Blocks until idle() or `timeout_s` passed; returns idle().
  bool waitIdle(double timeout_s);
  /// The template's rig, needed to pose by joints (JointPoser; core/solve/joint_pose.h). Until
  /// it is set, a request with joint angles fails (the last good mesh stays).
  void setRig(std::shared_ptr<const TemplateRig> rig);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace panoman::editor
