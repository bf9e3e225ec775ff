#pragma once
// MakeHuman's assets in the project (assets/makehuman/, docs/formats.md "MakeHuman"): the
// importer that turns a MakeHuman data folder into the compact form, and the loader of that
// form.
//
// The compact form, a folder:
//   targets.npz     every targets/**/*.target of the data folder, by its path relative to
//                   targets/ without ".target" (e.g. "macrodetails/african-female-young"): arrays
//                   "<name>/indices" (int32, #N, strictly increasing base.obj vertices) and
//                   "<name>/offsets" (float32, #N by 3, decimetres); deflated
//   everything else as in the data folder, byte for byte, after validation: 3dobjs/base.obj,
//   rigs/*.mhskel, rigs/*.mhw, modifiers/*.json, poses/*, poseunits/*, eyes/**

#include <functional>
#include <map>
#include <string>
#include <vector>

#include "core/io/makehuman.h"
#include "core/io/npz.h"

namespace panoman {

/// Called as the importer advances: stage name, items done, items in the stage.
using MhProgress = std::function<void(const std::string& stage, int done, int total)>;

struct MhImportSummary {
  int vertexCount = 0;           ///< base.obj's vertices
  int targetCount = 0;           ///< .target files
  long long targetTextBytes = 0;  ///< their size as text
  long long targetsNpzBytes = 0;  ///< size of the targets.npz written
  std::vector<std::string> copied;  ///< other files copied, relative paths, sorted
  long long copiedBytes = 0;
};

/// Reads the MakeHuman data folder `dataDir` (MakeHuman's layout: 3dobjs/base.obj and targets/
/// are required; rigs/, modifiers/, poses/, poseunits/, eyes/ and anything else are copied),
/// validates every file it knows (.target, .obj, .mhskel, .mhw, .json, .bvh; indices against
/// base.obj's vertex count) and only then writes the compact form into `outDir` (created if
/// needed), each file atomically. Throws panoman::Error naming the first bad file; nothing is
/// written then. `outDir` must not be `dataDir`.
MhImportSummary importMakeHuman(const std::string& dataDir, const std::string& outDir,
                                const MhProgress& progress = {});

/// The targets as targets.npz holds them (see the top of this file).
NpzArchive mhTargetsToNpz(const std::map<std::string, MhTarget>& targets);

/// The targets of a targets.npz archive, checked: every array has its partner, the dtypes and
/// shapes above, finite offsets, strictly increasing indices in [0, vertexCount) (any
/// non-negative index when vertexCount < 0). `source` names the archive in messages.
std::map<std::string, MhTarget> mhTargetsFromNpz(const NpzArchive& archive,
                                                 const std::string& source, int vertexCount);

/// What later work uses of MakeHuman.
struct MakeHumanAssets {
  std::string dir;                           ///< the compact folder read
  MhBaseMesh base;                           ///< 3dobjs/base.obj
  std::map<std::string, MhTarget> targets;   ///< targets.npz
  MhSkeleton skeleton;                       ///< rigs/default.mhskel
  MhWeights weights;                         ///< rigs/default_weights.mhw
  MhModifiers modifiers;                     ///< modifiers/modeling_modifiers.json

  /// dir / relative (e.g. "poses/tpose.bvh"), for the files read on demand.
  std::string path(const std::string& relative) const;
};

/// Loads the compact form from `dir` (normally assets/makehuman), with the checks of every
/// reader, indices against base.obj, and the weights' bones against the skeleton's. Throws
/// panoman::Error naming the file at fault (and to rerun `panoman import-makehuman` if missing).
MakeHumanAssets loadMakeHumanAssets(const std::string& dir);

}  // namespace panoman
