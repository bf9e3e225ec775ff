#pragma once
// Reading a training dataset in the layout `panoman synth` writes (core/data/synth.h), so that the
// built-in data and a user's own registered meshes go through the same trainer. Only what
// training needs is read: per subset the posed vertices, the identities' rest shapes and which
// identity each sample has, and the rest shapes of the whole population for the shape PCA.
// theta.npy is read when present (the labels of the posing parameters).

#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "core/geometry/mesh.h"
#include "core/geometry/topology.h"

namespace panoman {

/// One subset (body, face or hand) of a dataset; float32 as stored.
struct DatasetSubset {
  std::string name;
  int samples = 0;
  int identities = 0;             ///< rows of rest
  std::vector<float> vertices;    ///< samples x #V x 3
  std::vector<float> rest;        ///< identities x #V x 3
  std::vector<std::int32_t> identity;  ///< samples, row of rest of each sample
  std::vector<float> theta;       ///< samples x thetaColumns (empty when theta.npy is absent)
  int thetaColumns = 0;

  /// Sample i's posed vertices / its identity's rest shape (#V by 3, double).
  Points sample(int i, int numVertices) const;
  Points restOf(int i, int numVertices) const;
  /// Row `id` of rest (#V by 3, double): identity id's rest shape.
  Points identityRest(int id, int numVertices) const;
};

struct Dataset {
  std::string dir;
  int numVertices = 0;
  int identities = 0;
  std::vector<float> shapeRest;  ///< identities x #V x 3 (shape/rest.npy)
  /// Identities whose shapes the 10 slider components span first (shape/slider_identities.npy,
  /// int32, increasing, each in [0, identities)); empty when the file is absent: all of them.
  std::vector<std::int32_t> sliderIdentities;
  /// subsets[g] for g in ModelGroup order: body, face, hand.
  std::array<DatasetSubset, 3> subsets;

  Points identityRest(int i) const;
};

/// Names of the subsets in group order.
inline constexpr const char* kDatasetSubsets[3] = {"body", "face", "hand"};

/// Reads the dataset in `dir` for the mesh topology `topo` (the template's). Every mesh must have
/// topo.numVertices() vertices (a dataset is only usable when registered to the template), every
/// value must be finite and every identity index in range; a sample or rest shape with an edge
/// of length 0, or a sample whose edges stretch or shrink by more than a factor of 10 against its
/// rest shape, is not registered to the template. Throws panoman::Error with one line naming the
/// file and the problem (missing folder or file, wrong shape, NaN, ...). readDataset followed by
/// checkDatasetRegistered.
Dataset loadDataset(const std::string& dir, const Topology& topo, int threads = 2);

/// Everything loadDataset checks but the samples' registration (fast: shapes, dtypes, values,
/// indices, rest shapes), so that a program can check its options against the counts before the
/// longer per-sample check.
Dataset readDataset(const std::string& dir, const Topology& topo);

/// The per-sample part: no sample edge of length 0 or stretched beyond a factor of 10 against its
/// rest. On `threads` threads, reporting progress(stage, done, total) if given.
void checkDatasetRegistered(const Dataset& data, const Topology& topo, int threads = 2,
                            const std::function<void(const std::string&, int, int)>& progress = {});

}  // namespace panoman
