#pragma once
// Face landmarks of the template, found from its geometry and topology (not typed in): named
// vertices (nose tip, mouth corners, eye corners, brows, ...) and the vertex loops where the lips
// meet and around each eye slit. They are computed once on the template; every identity shares
// the template's vertex order, so the same indices mark the same places on every rest shape.

#include <string>
#include <string_view>
#include <vector>

#include "core/geometry/mesh.h"

namespace panoman {

/// One named landmark: a vertex of the template.
struct FaceLandmark {
  std::string name;  ///< e.g. "nose_tip", "mouth_corner_L"; _L / _R is the character's left / right
  int vertex = -1;   ///< index into the template's vertices
};

/// Landmarks of the face. Conventions: the character faces +z with its left at +x; every name
/// ending in _L has a partner ending in _R whose vertex is its mirror image (x -> -x).
struct FaceLandmarks {
  /// Every landmark of faceLandmarkNames(), in that order.
  std::vector<FaceLandmark> points;
  /// The lip contact line: the closed edge loop where upper and lower lip meet, in front of the
  /// mouth bag. Starts at mouth_corner_L, runs along the upper lip (through stomion_upper) to
  /// mouth_corner_R and back along the lower lip (through stomion_lower); no vertex repeats.
  std::vector<int> lipLoop;
  /// The eyelid rims: the closed edge loop around each eye slit, where the lid margin lies on the
  /// eye socket's sphere. Starts at the inner corner (eye_inner_*), runs along the upper lid
  /// (through upper_lid_*) to the outer corner and back along the lower lid. eyelidLoopR is the
  /// mirror image of eyelidLoopL, vertex by vertex.
  std::vector<int> eyelidLoopL, eyelidLoopR;

  /// The vertex of the landmark called `name`; throws Error if there is none.
  int vertex(std::string_view name) const;
};

/// Names of the landmarks, in the order of FaceLandmarks::points. Midline landmarks (x = 0)
/// first, then _L / _R pairs.
const std::vector<std::string>& faceLandmarkNames();

/// Finds the landmarks on the template (loadTemplate(): 13380 vertices, quads split into
/// consecutive triangle pairs, mirror-symmetric). How:
///   - the midline is the loop of vertices that are their own mirror image; walking it gives the
///     profile: nose tip (largest z in the top 15 % of the body), nasal base (subnasale: deepest
///     point below the chord from nose tip to upper lip), upper lip (largest z between them and the
///     mouth), stomion_upper (first lowest point walking down from the nose), nasion (first
///     deepest point walking up), glabella, forehead (half way from glabella to the head top);
///   - the lip contact loop is the quad edge loop through stomion_upper; it passes through the
///     lower lip's top (stomion_lower) and encloses the mouth bag; the mouth corners are its two
///     points farthest apart; walking on from stomion_lower gives lower lip, labiomental fold,
///     chin (pogonion), chin bottom (where the profile turns backwards) and throat;
///   - each eye socket is the largest concave patch (mean curvature below -5 / (head top - nose
///     tip)) of its half of the upper face; a trimmed least-squares sphere fits it; the eyelid rim
///     is the closed quad loop around that sphere's forward axis with the smallest projected
///     area (the narrowest opening); its two farthest points are the eye corners, and the lid
///     midpoints are the loop vertices nearest the corners' bisecting plane;
///   - brows, cheeks and the nose wing (alar) are where rays along -z at heights and widths set by
///     the eyes and mouth meet the skin; the ear is the deepest point of the largest concave patch
///     on the side of the head (the concha); the jaw angle is where a ray along -x, below the
///     mouth and in front of the ear, meets the skin.
/// Left landmarks are searched on the +x half; right ones are their mirror images.
///   V  #V by 3 template positions (m);  F  #F by 3 triangles (pairs 2k, 2k+1 form quad k)
/// Throws Error naming the step that failed if the mesh is not of that kind.
FaceLandmarks computeFaceLandmarks(const Points& V, const Triangles& F);

/// Writes the landmarks as JSON: {"landmarks": [{"name", "vertex", "position": [x, y, z]}, ...],
/// "lip_loop": [...], "eyelid_loop_L": [...], "eyelid_loop_R": [...]} with positions (m) taken
/// from V (the template). Throws Error naming the file if it cannot be written.
void writeFaceLandmarks(const std::string& path, const FaceLandmarks& landmarks, const Points& V);

/// Reads a file written by writeFaceLandmarks (positions are ignored). Throws Error naming the
/// file if it is missing, is not such JSON, or lacks a landmark of faceLandmarkNames().
FaceLandmarks readFaceLandmarks(const std::string& path);

}  // namespace panoman
