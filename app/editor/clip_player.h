#pragma once
// The timeline's frames, computed in the background (issue 20, item 2), GL-free: a thread of its
// own beside the MeshWorker, so the document's mesh keeps answering the sliders while a clip's
// frames are posed.
//
// A source is either a BVH clip or a list of documents (the keyframed animation sampled at its
// fps). A clip is retargeted and toned exactly as `panoman animate` does it (retargetClip,
// makeFoldFree: core/solve/animation.h, core/rig/fold_free.h) and each frame posed by joints
// (makeFramePoser: JointPoser refined, theta -> beta -> g, Eq. 3-5) at the current alpha, then
// placed with its root joint where the rest skeleton has it (the root's motion is the glTF
// node's, as in animate's file). Documents are evaluated by a MeshWorker of the player's own
// (the same evaluation and handle solve as the viewport's, to full tolerance).
//
// Frames are published one by one as they are done. A new source or a new alpha replaces the
// running job: the thread notices it between two frames (one frame's posing, ~0.1-0.4 s, is the
// longest it waits), and the destructor stops and joins it the same way.
#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "app/editor/editor_doc.h"
#include "core/io/gltf_io.h"
#include "core/model/model.h"
#include "core/rig/eyes.h"
#include "core/rig/template_rig.h"

namespace panoman::editor {

struct ClipRequest {
  std::string path;    ///< .bvh
  double fps = 30;     ///< output rate (resampled)
  std::string frames;  ///< "A:B" of the BVH's frames (B excluded); empty: all
};

struct ClipStatus {
  enum class Source { None, Clip, Documents };
  Source source = Source::None;
  std::uint64_t generation = 0;  ///< changes whenever the frames start again
  std::string name;              ///< the clip's path, or "keyframes"
  double fps = 0;
  int total = 0;               ///< frames of the source (0 while it is read)
  int done = 0;                ///< frames computed
  bool busy = false;           ///< still computing
  std::string error;           ///< the job failed (the frames done so far are kept)
  double framesPerSecond = 0;  ///< frames computed per second so far (after the preparation)
  double prepare_s = 0;        ///< retargeting and toning (clips)
};

class ClipPlayer {
 public:
  /// `model` must outlive the player. `notify` (may be empty) is called from the thread after
  /// each frame.
  explicit ClipPlayer(const PanoManModel& model, std::function<void()> notify = {});
  ~ClipPlayer();
  ClipPlayer(const ClipPlayer&) = delete;
  ClipPlayer& operator=(const ClipPlayer&) = delete;

  /// Reads and checks the clip now (the file, the frame range, the fps, the retargeting: Error
  /// with one line naming the file), then computes its frames at shape `alpha` in the background.
  void loadClip(const ClipRequest& request, const Eigen::VectorXd& alpha);
  /// Computes the meshes of `docs` (one frame each, at `fps`) in the background. Throws Error for
  /// no documents or a bad fps.
  void loadDocuments(std::vector<EditorDoc> docs, double fps);
  /// A clip's frames again at another shape (nothing for documents or the same alpha).
  void setAlpha(const Eigen::VectorXd& alpha);
  /// The alpha a clip is computed at (empty without a clip).
  Eigen::VectorXd alpha() const;

  ClipStatus status() const;
  /// Frame k's mesh (#V by 3) once computed, else null.
  std::shared_ptr<const Points> frame(int k) const;
  /// The computed frame nearest to k (k itself when computed), or -1 when none is.
  int nearestComputed(int k) const;
  /// Blocks until the frames are all computed (or the job failed) or `timeout_s` passed;
  /// returns whether nothing is being computed.
  bool waitDone(double timeout_s) const;

  /// The glTF of the frames (core/solve/animation.h's animationGlb, as animate writes it, at
  /// animate's default 0.1 mm sparse tolerance), with the UVs and the animated eyes of
  /// `dressing` when given (the model's, loadBodyDressing). Throws Error naming `path` unless
  /// every frame is computed.
  GlbOptions animation(const std::string& path, Points& rest,
                       const BodyDressing* dressing = nullptr) const;

  /// The template rig (built once, on first use; shared with the frames' posing). Throws Error
  /// when the model is not on the template's mesh and skeleton.
  std::shared_ptr<const TemplateRig> rig() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace panoman::editor
