#pragma once
// Biovision hierarchy (BVH) motion files: a strict reader and forward kinematics. A BVH file
// holds one skeleton (joints with offsets from their parents and the channels each joint is
// animated by) and a table of frames, one row of channel values per frame. The data drives a
// human skeleton by retargeting (joint-name mapping), so the reader keeps everything a retargeter
// needs: names, the hierarchy, rest offsets, channel order, end sites and the frame time.
//
// Units and axes are the file's own; the format records neither. The three files Debian ships in
// /usr/share/assimp/models/BVH are y-up with the character facing +z and its left at +x; the
// two CMU conversions (01_01, 01_03) appear to keep CMU's ASF unit, 0.056444 m (CMU's factor
// 2.54 cm / 0.45; it makes their femurs, 7.16 and 7.43 units, 0.40 and 0.42 m), and Boxing_Toes
// is in centimetres (femur 42.2).
//
// Geometry conventions (every function below uses them):
//   - A rotation channel of a degrees about axis X, Y or Z is the right-handed rotation
//     Rx(a), Ry(a), Rz(a) acting on column vectors (Rz(90) takes +x to +y).
//   - A joint's local rotation composes its rotation channels in the order the file lists them:
//     "CHANNELS 3 Zrotation Xrotation Yrotation" gives R = Rz * Rx * Ry.
//   - A joint's local translation is its OFFSET plus its position channels (0 where absent).
//   - Global rotation G_j = G_parent * R_j; global position p_j = p_parent + G_parent * t_j;
//     for the root G = R_root and p = t_root. An end site of joint j sits at p_j + G_j * endSite.

#include <Eigen/Core>
#include <string>
#include <string_view>
#include <vector>

#include "core/geometry/mesh.h"

namespace panoman {

/// One animated degree of freedom of a joint. Positions are in file units, rotations in degrees.
enum class BvhChannel { Xposition, Yposition, Zposition, Xrotation, Yrotation, Zrotation };

/// The channel's name as a BVH file spells it ("Xposition", ..., "Zrotation").
std::string_view bvhChannelName(BvhChannel channel);

/// True for Xrotation, Yrotation and Zrotation.
bool isRotation(BvhChannel channel);

/// A ROOT or JOINT block of the hierarchy.
struct BvhJoint {
  std::string name;  ///< as in the file, leading and trailing blanks removed (inner ones kept)
  int parent = -1;   ///< index into BvhMotion::joints, -1 for the root (and only the root)
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();  ///< rest position relative to the parent,
                                                     ///< in the parent's frame (file units)
  std::vector<BvhChannel> channels;  ///< 3 or 6 distinct channels, in file (column) order
  int firstChannel = 0;     ///< column of channels[0] in a frame row; the joint's columns are
                            ///< firstChannel .. firstChannel + channels.size() - 1
  bool hasEndSite = false;  ///< the block contains an "End Site" (at most one per joint)
  Eigen::Vector3d endSite = Eigen::Vector3d::Zero();  ///< the End Site's OFFSET, relative to this
                                                      ///< joint in its frame (file units); zero
                                                      ///< when hasEndSite is false
  long long line = 0;  ///< 1-based line of the ROOT / JOINT keyword in the file, for messages

  /// Column in a frame row of this joint's `channel`, or -1 if the joint has no such channel.
  int column(BvhChannel channel) const;
};

/// Frame table: one row per frame, one column per channel (row-major, a row is contiguous).
using BvhFrames = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

/// The contents of a BVH file.
struct BvhMotion {
  /// Depth-first file order: joints[0] is the root, every parent comes before its children, and
  /// the joints' channel columns follow each other in the same order, covering a row exactly.
  std::vector<BvhJoint> joints;
  double frameTime_s = 0;  ///< seconds per frame ("Frame Time:"), finite and > 0
  int declaredFrames = 0;  ///< the header's "Frames:" count; equals frames.rows() unless the
                           ///< file was read with BvhReadOptions::keepRowsBeyondFrameCount
  /// #frames by #channels values, channels in joint order, each joint's in its file order;
  /// positions in file units, rotations in degrees; all finite. #frames >= 1.
  BvhFrames frames;

  int frameCount() const { return static_cast<int>(frames.rows()); }
  int channelCount() const { return static_cast<int>(frames.cols()); }
  /// Index of the joint called `name` (exact, case-sensitive match), -1 if there is none.
  int jointIndex(std::string_view name) const;
  /// Indices of the joints whose parent is `joint`, in file order. Precondition: `joint` is a
  /// joint index.
  std::vector<int> children(int joint) const;
};

/// Choices for input that a strict reader would reject but real files contain.
struct BvhReadOptions {
  /// Frame rows after the header's "Frames:" count. Some exporters write a count one short
  /// (Debian's Boxing_Toes.bvh declares 3069 frames and holds 3070 well-formed rows).
  /// false (default): such a row is an error naming its line.
  /// true: they are read with the same checks and kept; BvhMotion::declaredFrames still holds
  /// the header's count. Fewer rows than declared is an error either way.
  bool keepRowsBeyondFrameCount = false;
};

/// Reads a BVH file.
///
/// Inputs:
///   path     the file to read. The accepted grammar, one statement per line (blank lines
///            anywhere; tokens separated by spaces or tabs; LF or CRLF line ends; an optional
///            UTF-8 byte-order mark; keywords case-sensitive):
///              HIERARCHY
///              ROOT <name>                       exactly one ROOT
///              {                                 braces on lines of their own
///                OFFSET <x> <y> <z>              first in every block
///                CHANNELS <n> <channel>...       second in every JOINT/ROOT block; n is 3 or 6,
///                                                the channels distinct, named as BvhChannel
///                JOINT <name> { ... }            any number of child joints, names unique
///                End Site { OFFSET <x> <y> <z> } at most one per joint
///              }
///              MOTION
///              Frames: <n>                       an integer, 1 <= n, and at most one frame per
///                                                2 * #channels bytes of the rest of the file
///              Frame Time: <seconds>             finite and > 0
///              <#channels numbers>               n rows, one per line, all finite
///            A name is the rest of its line; it may contain blanks but not '{' or '}'.
///            Nothing but blank lines may follow the last row (see `options`).
///   options  tolerances for known exporter quirks (none by default)
/// Returns the hierarchy and the frame table.
/// Throws panoman::Error with a one-line message "<path>:<line>: <problem>" on any departure
/// from the grammar: a missing file ("<path>: ..."), a file not starting with HIERARCHY, an
/// unknown keyword, unbalanced braces, a missing OFFSET or CHANNELS, a channel count other than
/// 3 or 6, an unknown or repeated channel, a duplicate joint name, a missing MOTION section, a
/// frame count that is not a positive integer or that the rest of the file is too short to hold
/// (checked before the table is allocated), a frame time that is not positive, a row with too
/// few or too many numbers, a NaN or infinite value, trailing text, or a truncated file.
BvhMotion readBvh(const std::string& path, const BvhReadOptions& options = {});

/// Parses BVH text held in memory, exactly as readBvh parses a file's contents.
///   text    the file's bytes
///   source  names the text in error messages ("<source>:<line>: <problem>"), e.g. its path
BvhMotion parseBvh(std::string_view text, const std::string& source,
                   const BvhReadOptions& options = {});

/// Local rotation of `joint` at `frame`: its rotation channels composed in file order (see the
/// conventions at the top); the identity for a joint without rotation channels or at frame -1.
///   frame  frame index in [0, motion.frameCount()), or -1 for the rest pose (all channels 0)
///   joint  joint index in [0, motion.joints.size())
/// Throws panoman::Error if `frame` or `joint` is out of range.
Eigen::Matrix3d localRotation(const BvhMotion& motion, int frame, int joint);

/// Local translation of `joint` at `frame` (file units): its OFFSET plus its position channels.
/// For the root this is its global position. Arguments and errors as for localRotation.
Eigen::Vector3d localTranslation(const BvhMotion& motion, int frame, int joint);

/// Global position of the root at `frame` (file units): localTranslation(motion, frame, 0).
///   frame  frame index in [0, motion.frameCount()), or -1 for the rest pose (the root's OFFSET)
Eigen::Vector3d rootTranslation(const BvhMotion& motion, int frame);

/// A skeleton posed by forwardKinematics, in the file's units and axes (not metres, unlike
/// the meshes' Points).
struct BvhPose {
  Points positions;                        ///< #J by 3 global joint positions, row j = joints[j]
  std::vector<Eigen::Matrix3d> rotations;  ///< #J global rotations G_j (joint frame to world)
  /// #J by 3 end-site positions: row j is the End Site of joints[j] when it has one, and a copy
  /// of positions.row(j) (a zero-length segment) when it has none. Never NaN.
  Points endSites;
};

/// Global joint positions and rotations at `frame` (see the conventions at the top).
///   frame  frame index in [0, motion.frameCount()), or -1 for the rest pose: every channel 0,
///          so rotations are identities, the root is at its OFFSET and every joint at the sum
///          of the offsets along its chain.
/// Precondition: `motion` satisfies the invariants readBvh guarantees (parents before children,
/// channel columns within the frame table). Throws panoman::Error if `frame` is out of range.
BvhPose forwardKinematics(const BvhMotion& motion, int frame);

}  // namespace panoman
