#pragma once
// Shape PCA of rest shapes (paper Eq. 2): B_S(alpha) = mean + S alpha.

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "core/geometry/mesh.h"

namespace panoman {

struct ShapePca {
  Points mean;  ///< #V by 3 mean rest shape (m)
  /// k by 3#V: row i is basis S_i flattened (x0, y0, z0, x1, ...), scaled by its standard
  /// deviation, so alpha ~ N(0, I) spans the population.
  Eigen::MatrixXd basis;
  Eigen::VectorXd stddev;             ///< k standard deviations (m) of the unit directions
  Eigen::VectorXd explainedVariance;  ///< k fractions of the total variance, decreasing
};

/// PCA of `shapes` (each #V by 3, same topology), keeping k components (k < number of shapes).
/// Computed through the Gram matrix of the centred shapes, so the cost grows with the number of
/// shapes squared, not with #V squared.
ShapePca computeShapePca(const std::vector<Points>& shapes, int k);

/// PCA about a given centre instead of the data mean (e.g. the template, so that alpha = 0 is the
/// template): the principal directions of the second moments of shapes - centre, stddev their
/// root-mean-square extents. pca.mean is `centre`; explainedVariance is relative to the total
/// second moment. Same preconditions as computeShapePca.
ShapePca computeShapePcaAbout(const std::vector<Points>& shapes, const Points& centre, int k);

/// The shape PCA of the model file (paper Eq. 2, about `centre`), in two stages when `first`
/// names at least kFirst + 1 of the shapes (indices into `shapes`): the first min(k, kFirst)
/// components are the PCA of those shapes alone, the rest the PCA of what every shape keeps
/// after its projection onto them (so they are orthogonal to the first). With `first` empty,
/// or too short, computeShapePcaAbout(shapes, centre, k). The built-in data lists MakeHuman's
/// macro bodies, so the 10 sliders span MakeHuman's people and the local variation follows.
/// explainedVariance is relative to each stage's own total.
ShapePca sliderFirstShapePca(const std::vector<Points>& shapes,
                             const std::vector<std::int32_t>& first, const Points& centre, int k,
                             int kFirst = 10);

/// mean + sum_i alpha_i S_i.  alpha  up to k coefficients (missing ones are 0).
Points shapeFromAlpha(const ShapePca& pca, const Eigen::VectorXd& alpha);

/// Least-squares coefficients of `shape` in the basis.
Eigen::VectorXd alphaFromShape(const ShapePca& pca, const Points& shape);

}  // namespace panoman
