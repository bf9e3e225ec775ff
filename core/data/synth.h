#pragma once
// The built-in training data (paper §4.3, sized for this machine): a population of identities
// and three subsets — H_B body poses (retargeted CMU motion capture and poses sampled within
// joint limits), H_F facial expressions, H_H hand gestures — each sample labelled with its
// identity, rest shape and the parameters theta that made it.
//
// Layout written to the output folder:
//   meta.json                      seed, versions, counts, joint and parameter names, quality
//   shape/rest.npy                 float32 #I x #V x 3, every identity's rest shape
//   shape/params.npy               float32 #I x #P, the identity parameters that made them
//   {body,face,hand}/vertices.npy  float32 N x #V x 3
//   {body,face,hand}/rest.npy      float32 #I_s x #V x 3, the subset's identities
//   {body,face,hand}/identity.npy  int32 N, row of the subset's rest.npy
//   {body,face,hand}/theta.npy     float32 N x (3 #J + #X): axis-angle of every joint (rad, rest-
//                                  relative, rest-world axes), then the #X expression weights
//   {body,face,hand}/meta.json     counts and column names
//   {body,face,hand}/contact_sheet.png, contact_sheet.png

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "core/rig/template_rig.h"

namespace panoman {

struct SynthOptions {
  std::string outDir;
  bool quick = false;  ///< a small dataset for tests (seconds, not minutes)
  std::uint64_t seed = 1;
  int threads = 2;
  std::string bvhDir = "/usr/share/assimp/models/BVH";
  std::string assetsDir;  ///< for the face landmarks; empty: defaultAssetsDir()
  /// Face units (expression unit types or face pose units, core/rig/face_units.h) the face subset
  /// never shows, each with its left / right partner: for validating on unit types the model has
  /// not seen. Throws Error (checkSynthInputs) on an unknown name.
  std::vector<std::string> holdOutUnits;
  /// Share of the face samples made by the synthetic face rig (core/rig/face_rig.h) instead of
  /// MakeHuman's units, in [0, 1].
  double faceRigShare = 0.0;
  /// Only the face subset at its full size; body and hand get a handful of samples (for
  /// `build-model --face-from`, which retrains the face components only).
  bool faceOnly = false;
  /// Called as work advances: stage name, items done, items in the stage.
  std::function<void(const std::string&, int, int)> progress;
};

struct SubsetQuality {
  std::string name;
  int samples = 0, identities = 0;
  int rejected = 0;                  ///< draws replaced because they failed the checks below
  double worstInvertedFraction = 0;  ///< largest fraction of flipped triangles in a sample
  double minEdgeRatio = 1, maxEdgeRatio = 1;  ///< over all samples, posed / rest edge length
  bool finite = true;
};

struct SynthReport {
  int identities = 0;
  int identitySelfIntersectionsMax = 0;   ///< beyond the template's own
  std::vector<double> explainedVariance;  ///< of the first 10 shape components
  std::vector<SubsetQuality> subsets;
  double seconds = 0;
};

/// Checks what can be checked before any work: the output folder can be created, the motion
/// capture clips read and map to the skeleton. Throws Error naming the file.
void checkSynthInputs(const TemplateRig& rig, const SynthOptions& options);

/// Synthesises the dataset into options.outDir (created if missing; files written atomically).
/// Deterministic for a fixed seed: the same bytes on every run, whatever the thread count.
SynthReport synthesiseDataset(const TemplateRig& rig, const SynthOptions& options);

}  // namespace panoman
