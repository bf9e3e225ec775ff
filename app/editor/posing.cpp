#include "app/editor/posing.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <numbers>

#include "core/base/error.h"
#include "core/io/makehuman.h"
#include "core/io/mesh_image.h"
#include "core/io/template_mesh.h"
#include "core/rig/skeleton.h"
#include "render/picking.h"

namespace panoman::editor {

namespace {

bool endsWith(const std::string& s, const char* tail) {
  const std::string t(tail);
  return s.size() >= t.size() && s.compare(s.size() - t.size(), t.size(), t) == 0;
}

bool hasSkeleton(const EditorState& s) { return s.model && !s.skeleton.names.empty(); }

void checkJoint(const EditorState& s, int j) {
  if (!hasSkeleton(s)) throw Error("this model has no skeleton to pose");
  if (j < 0 || j >= static_cast<int>(s.skeleton.names.size()))
    throw Error("joint " + std::to_string(j) + " is out of range");
}

void requireRig(const EditorState& s) {
  if (!hasSkeleton(s)) throw Error("this model has no skeleton to pose");
  if (!s.rig) throw Error("the skeleton is still loading");
}

}  // namespace

void startPosing(EditorState& s) {
  s.skeleton = Joints();
  s.jointLimits.clear();
  s.jointMirror.clear();
  s.skeletonJoints = Points();
  s.selectedJoint = -1;
  s.ikHandles.clear();
  s.activeIk = -1;
  s.draggingIk = false;
  s.ikJointsAlpha = Eigen::VectorXd();
  s.rig.reset();
  s.betaMirror.reset();
  s.poseLibrary = PoseLibrary();
  if (s.poseFolder.empty()) s.poseFolder = userPoseFolder();
  if (!s.model) return;
  const PanoManModel& m = *s.model;
  // JointPoser needs the template's vertices and the rig's joints (core/solve/joint_pose.h).
  if (m.numJoints() == 0 || m.jointRegressor.rows() != m.numJoints() ||
      m.jointRegressor.cols() != m.numVertices() || m.numVertices() != kMhBodyVertexCount)
    return;
  s.skeleton.names = m.jointNames;
  s.skeleton.parents = m.jointParents;
  s.skeleton.rest = m.jointRegressor * m.shapeMean;
  s.jointLimits = jointAxes(s.skeleton);
  s.jointMirror = jointMirrorMap(s.skeleton.names);
  s.ikHandles = ikHandles(s.skeleton);
  s.skeletonJoints = s.skeleton.rest;
  const std::vector<std::string> names = m.jointNames;
  const std::string folder = s.poseFolder;
  // openModel waits for this thread before the model goes.
  const PanoManModel* model = s.model.get();
  s.posingAssets = std::async(std::launch::async, [names, folder, model] {
    EditorState::PosingAssets a;
    try {
      auto rig = std::make_shared<TemplateRig>(buildTemplateRig(kTemplatePath, defaultAssetsDir()));
      if (rig->skin.joints.names != names)
        throw Error("the model's joints are not the template skeleton's");
      a.library = builtinPoseLibrary(*rig);
      a.names = nameComponents(*model, rig->skin);
      a.rig = std::move(rig);
      try {
        addUserPoses(a.library, folder);
      } catch (const std::exception& e) {
        a.error = std::string("user poses not loaded: ") + e.what();
      }
    } catch (const std::exception& e) {
      a.rig.reset();
      a.error = std::string("posing by joints unavailable: ") + e.what();
    }
    return a;
  });
}

bool takePosing(EditorState& s, bool wait) {
  if (!s.posingAssets.valid()) return false;
  if (!wait && s.posingAssets.wait_for(std::chrono::seconds(0)) != std::future_status::ready)
    return false;
  EditorState::PosingAssets a = s.posingAssets.get();
  s.rig = std::move(a.rig);
  s.poseLibrary = std::move(a.library);
  for (auto& kind : s.componentNames)
    for (auto& group : kind) group.clear();
  for (const ComponentName& n : a.names) {
    const ComponentRef c = parseComponent(n.id, *s.model);
    auto& list = s.componentNames[c.kind][c.group];
    if (list.size() <= static_cast<std::size_t>(c.index))
      list.resize(static_cast<std::size_t>(c.index) + 1);
    list[static_cast<std::size_t>(c.index)] = n.region + " · " + n.action;
  }
  if (s.worker && s.rig) s.worker->setRig(s.rig);
  if (!a.error.empty()) s.status = a.error;
  return true;
}

bool canPoseJoints(const EditorState& s) { return hasSkeleton(s) && s.rig != nullptr; }

void updateSkeletonJoints(EditorState& s, const Points& posedJoints) {
  if (!hasSkeleton(s)) return;
  if (posedJoints.rows() == static_cast<Eigen::Index>(s.skeleton.names.size()))
    s.skeletonJoints = posedJoints;
  else if (s.V.rows() == s.model->numVertices())
    s.skeletonJoints = s.model->jointRegressor * s.V;
}

int jointIndex(const EditorState& s, const std::string& name) {
  const auto it = std::find(s.skeleton.names.begin(), s.skeleton.names.end(), name);
  if (it == s.skeleton.names.end())
    throw Error("joint '" + name + "': no such joint (the joints are listed in README.md, " +
                "Posing by joints)");
  return static_cast<int>(it - s.skeleton.names.begin());
}

Eigen::Vector3d jointAngles(const EditorState& s, int j) {
  if (j < 0 || j >= static_cast<int>(s.skeleton.names.size())) return Eigen::Vector3d::Zero();
  const auto it = s.doc.jointsDeg.find(s.skeleton.names[static_cast<std::size_t>(j)]);
  return it == s.doc.jointsDeg.end() ? Eigen::Vector3d::Zero() : it->second;
}

void setJointAngles(EditorState& s, int j, const Eigen::Vector3d& degrees, bool inProgress) {
  checkJoint(s, j);
  requireRig(s);
  if (!degrees.allFinite()) throw Error("joint angles must be finite");
  const auto ju = static_cast<std::size_t>(j);
  const Eigen::Vector3d d = clampToLimits(s.jointLimits[ju], degrees);
  s.doc.jointsDeg[s.skeleton.names[ju]] = d;
  // Symmetric editing: the same numbers on the partner are the mirror image (joint_angles.h).
  const int p = s.jointMirror[ju];
  if (s.symmetric && p != j) s.doc.jointsDeg[s.skeleton.names[static_cast<std::size_t>(p)]] = d;
  changed(s);
  if (!inProgress) commit(s);
}

void endJointEdit(EditorState& s) {
  s.draggingJoint = false;
  commit(s);
}

void resetJoint(EditorState& s, int j) {
  checkJoint(s, j);
  const auto ju = static_cast<std::size_t>(j);
  if (s.doc.jointsDeg.empty()) return;
  // At rest, not erased: the body stays posed by joints (erasing the last one would hand the
  // pose back to the beta sliders).
  s.doc.jointsDeg[s.skeleton.names[ju]] = Eigen::Vector3d::Zero();
  const int p = s.jointMirror[ju];
  if (s.symmetric && p != j)
    s.doc.jointsDeg[s.skeleton.names[static_cast<std::size_t>(p)]] = Eigen::Vector3d::Zero();
  changed(s);
  commit(s);
}

void resetAllJoints(EditorState& s) {
  if (s.doc.jointsDeg.empty()) return;
  s.doc.jointsDeg.clear();
  s.doc.rootOffset_m.setZero();
  changed(s);
  commit(s);
}

int pickJoint(const EditorState& s, double x_px, double y_px) {
  if (!hasSkeleton(s) || !s.skeletonOn) return -1;
  std::vector<glm::dvec3> p;
  for (Eigen::Index j = 0; j < s.skeletonJoints.rows(); ++j)
    p.push_back({s.skeletonJoints(j, 0), s.skeletonJoints(j, 1), s.skeletonJoints(j, 2)});
  return render::pickPoint(p, s.camera, x_px, y_px, s.viewport_w, s.viewport_h, 9.0);
}

int ikHandleIndex(const EditorState& s, const std::string& name) {
  for (std::size_t k = 0; k < s.ikHandles.size(); ++k)
    if (s.ikHandles[k].name == name) return static_cast<int>(k);
  throw Error("IK handle '" + name + "': no such handle (hand_l, hand_r, foot_l, foot_r, " +
              "head, pelvis)");
}

Eigen::Vector3d ikHandlePosition(const EditorState& s, int k) {
  if (k < 0 || k >= static_cast<int>(s.ikHandles.size()))
    throw Error("IK handle " + std::to_string(k) + " is out of range");
  const int j = s.ikHandles[static_cast<std::size_t>(k)].joint;
  if (j >= s.skeletonJoints.rows()) throw Error("the skeleton is not drawn yet");
  return s.skeletonJoints.row(j).transpose();
}

int pickIkHandle(const EditorState& s, double x_px, double y_px) {
  if (!hasSkeleton(s) || !s.skeletonOn || !s.ikOn || !s.rig) return -1;
  std::vector<glm::dvec3> p;
  for (std::size_t k = 0; k < s.ikHandles.size(); ++k) {
    const Eigen::Vector3d q = ikHandlePosition(s, static_cast<int>(k));
    p.push_back({q.x(), q.y(), q.z()});
  }
  return render::pickPoint(p, s.camera, x_px, y_px, s.viewport_w, s.viewport_h, 12.0);
}

JointGizmo jointGizmo(const EditorState& s, int j, int segments) {
  checkJoint(s, j);
  const auto ju = static_cast<std::size_t>(j);
  JointGizmo g;
  g.centre = s.skeletonJoints.rows() > j ? s.skeletonJoints.row(j).transpose().eval()
                                         : s.skeleton.rest.row(j).transpose().eval();
  // The parent's world rotation at the current pose (the rest's when not posed by joints).
  Eigen::Matrix3d parent = Eigen::Matrix3d::Identity();
  const int p = s.skeleton.parents[ju];
  if (p >= 0 && !s.doc.jointsDeg.empty()) {
    std::vector<Eigen::Matrix3d> R;
    std::vector<Eigen::Vector3d> t;
    skeletonTransforms(s.skeleton, poseFromAngles(s.skeleton, s.jointLimits, s.doc.jointsDeg), R,
                       t);
    parent = R[static_cast<std::size_t>(p)];
  }
  const Eigen::Vector3d d = jointAngles(s, j) * (std::numbers::pi / 180.0);
  const Eigen::Matrix3d& A = s.jointLimits[ju].axes;
  const Eigen::Matrix3d Rx = Eigen::AngleAxisd(d.x(), Eigen::Vector3d::UnitX()).toRotationMatrix();
  const Eigen::Matrix3d Rz = Eigen::AngleAxisd(d.z(), Eigen::Vector3d::UnitZ()).toRotationMatrix();
  g.axes[0] = parent * A * Eigen::Vector3d::UnitX();
  g.axes[2] = parent * A * Rx * Eigen::Vector3d::UnitZ();
  g.axes[1] = parent * A * Rx * Rz * Eigen::Vector3d::UnitY();
  // The radius: a third of the bone to the first child, within 2-10 cm.
  double radius = 0.06;
  for (std::size_t c = 0; c < s.skeleton.parents.size(); ++c)
    if (s.skeleton.parents[c] == j) {
      radius = std::clamp(
          0.35 *
              (s.skeleton.rest.row(static_cast<Eigen::Index>(c)) - s.skeleton.rest.row(j)).norm(),
          0.02, 0.10);
      break;
    }
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector3d& a = g.axes[static_cast<std::size_t>(k)];
    const Eigen::Vector3d u = a.unitOrthogonal(), v = a.cross(u);
    for (int i = 0; i < segments; ++i) {
      const double phi = 2 * std::numbers::pi * i / segments;
      g.rings[static_cast<std::size_t>(k)].push_back(
          g.centre + radius * (std::cos(phi) * u + std::sin(phi) * v));
    }
  }
  return g;
}

namespace {

glm::dvec3 toScreen(const EditorState& s, const Eigen::Vector3d& p) {
  return render::projectToScreen(s.camera, {p.x(), p.y(), p.z()}, s.viewport_w, s.viewport_h);
}

// The angle (rad) of pixel (x, y) about the screen point c, counter-clockwise as seen (y up).
double screenAngle(const glm::dvec3& c, double x_px, double y_px) {
  return std::atan2(-(y_px - c.y), x_px - c.x);
}

}  // namespace

int pickGizmoRing(const EditorState& s, double x_px, double y_px) {
  if (!canPoseJoints(s) || !s.skeletonOn || s.selectedJoint < 0) return -1;
  const JointGizmo g = jointGizmo(s, s.selectedJoint);
  int best = -1;
  double bestDist = 8.0;
  for (int k = 0; k < 3; ++k) {
    const auto& ring = g.rings[static_cast<std::size_t>(k)];
    for (std::size_t i = 0; i < ring.size(); ++i) {
      const glm::dvec3 a = toScreen(s, ring[i]), b = toScreen(s, ring[(i + 1) % ring.size()]);
      if (a.z <= 0 || b.z <= 0) continue;
      // Distance from the pixel to the segment a-b on screen.
      const double ex = b.x - a.x, ey = b.y - a.y, len2 = ex * ex + ey * ey;
      const double t =
          len2 > 0 ? std::clamp(((x_px - a.x) * ex + (y_px - a.y) * ey) / len2, 0.0, 1.0) : 0.0;
      const double dx = a.x + t * ex - x_px, dy = a.y + t * ey - y_px;
      const double dist = std::sqrt(dx * dx + dy * dy);
      if (dist < bestDist) {
        bestDist = dist;
        best = k;
      }
    }
  }
  return best;
}

void beginGizmoDrag(EditorState& s, int ring, double x_px, double y_px) {
  requireRig(s);
  checkJoint(s, s.selectedJoint);
  if (ring < 0 || ring > 2) throw Error("a gizmo ring is 0 (x), 1 (y) or 2 (z)");
  const JointGizmo g = jointGizmo(s, s.selectedJoint);
  const glm::dvec3 c = toScreen(s, g.centre);
  const glm::dvec3 f = s.camera.forward();
  // A positive turn about an axis facing the eye is counter-clockwise on screen.
  const Eigen::Vector3d& a = g.axes[static_cast<std::size_t>(ring)];
  s.gizmoSign = a.dot(Eigen::Vector3d(f.x, f.y, f.z)) < 0 ? 1.0 : -1.0;
  s.gizmoRing = ring;
  s.gizmoLastAngle = screenAngle(c, x_px, y_px);
  s.draggingGizmo = true;
  s.draggingJoint = true;
}

void dragGizmoTo(EditorState& s, double x_px, double y_px) {
  if (!s.draggingGizmo || s.selectedJoint < 0) return;
  const glm::dvec3 c = toScreen(s, jointGizmo(s, s.selectedJoint, 3).centre);
  const double phi = screenAngle(c, x_px, y_px);
  double delta = phi - s.gizmoLastAngle;
  delta = std::remainder(delta, 2 * std::numbers::pi);  // across the +-pi seam
  s.gizmoLastAngle = phi;
  Eigen::Vector3d d = jointAngles(s, s.selectedJoint);
  d[s.gizmoRing] += s.gizmoSign * delta * 180.0 / std::numbers::pi;
  setJointAngles(s, s.selectedJoint, d, true);
}

void endGizmoDrag(EditorState& s) {
  if (!s.draggingGizmo) return;
  s.draggingGizmo = false;
  s.gizmoRing = -1;
  endJointEdit(s);
}

int pickBone(const EditorState& s, double x_px, double y_px) {
  if (!hasSkeleton(s) || !s.rig) return -1;
  const int v = pickVertex(s, x_px, y_px);
  const auto& W = s.rig->skin.weights;
  if (v < 0 || v >= W.rows()) return -1;
  int best = -1;
  double most = 0;
  for (Eigen::SparseMatrix<double, Eigen::RowMajor>::InnerIterator it(W, v); it; ++it)
    if (it.value() > most) {
      most = it.value();
      best = static_cast<int>(it.col());
    }
  return best;
}

void beginIkDrag(EditorState& s, int k) {
  requireRig(s);
  const Eigen::Vector3d at = ikHandlePosition(s, k);
  // The skeleton of the current identity, as the worker's joint poser has it.
  if (s.ikJointsAlpha.size() != s.doc.params.alpha.size() ||
      s.ikJointsAlpha != s.doc.params.alpha) {
    s.ikJoints = s.skeleton;
    s.ikJoints.rest = s.model->jointRegressor * modelRestShape(*s.model, s.doc.params.alpha);
    s.ikAxes = jointAxes(s.ikJoints);
    s.ikJointsAlpha = s.doc.params.alpha;
  }
  s.activeIk = k;
  s.draggingIk = true;
  s.ikAnchor = {at.x(), at.y(), at.z()};
  s.ikStart = {s.doc.jointsDeg,
               s.doc.jointsDeg.empty() ? Eigen::Vector3d::Zero().eval() : s.doc.rootOffset_m};
}

void dragIkTo(EditorState& s, const Eigen::Vector3d& target) {
  if (!s.draggingIk || s.activeIk < 0 || s.activeIk >= static_cast<int>(s.ikHandles.size())) return;
  if (!target.allFinite()) return;
  const IkHandle& h = s.ikHandles[static_cast<std::size_t>(s.activeIk)];
  IkHandleOptions o;
  if (s.keepFeet)
    for (const char* ankle : {"ankle_l", "ankle_r"}) {
      const auto it = std::find(s.skeleton.names.begin(), s.skeleton.names.end(), ankle);
      if (it != s.skeleton.names.end())
        o.pinnedAnkles.push_back(static_cast<int>(it - s.skeleton.names.begin()));
    }
  const IkHandleResult r = solveIkHandle(s.ikJoints, s.ikAxes, s.ikStart, h, target, o);
  s.doc.jointsDeg = r.pose.degrees;
  // A pose by joints even when only the root moved (an empty map would be a pose by beta).
  if (s.doc.jointsDeg.empty()) s.doc.jointsDeg[s.skeleton.names[0]] = Eigen::Vector3d::Zero();
  s.doc.rootOffset_m = r.pose.rootTranslation;
  if (s.symmetric)
    for (int j : h.chain) {
      const auto ju = static_cast<std::size_t>(j);
      const int p = s.jointMirror[ju];
      const auto it = s.doc.jointsDeg.find(s.skeleton.names[ju]);
      if (p != j && it != s.doc.jointsDeg.end())
        s.doc.jointsDeg[s.skeleton.names[static_cast<std::size_t>(p)]] = it->second;
    }
  changed(s);
}

void endIkDrag(EditorState& s) {
  if (!s.draggingIk) return;
  s.draggingIk = false;
  commit(s);
}

void applyPosePreset(EditorState& s, const std::string& name, double amount) {
  requireRig(s);
  if (!(amount >= 0.0 && amount <= 1.0)) throw Error("a preset's amount must be in [0, 1]");
  const PosePreset* p = s.poseLibrary.find(name);
  if (!p) throw Error("preset '" + name + "': no such preset in the pose library");
  s.libraryPreset = static_cast<int>(p - s.poseLibrary.presets.data());  // the panel shows it
  if (p->isBeta()) {
    applyBetaPreset(*s.model, p->betaPreset, amount, s.doc.params);
  } else if (amount == 1.0) {
    for (const auto& [joint, d] : p->jointsDeg) {
      const auto it = std::find(s.skeleton.names.begin(), s.skeleton.names.end(), joint);
      if (it == s.skeleton.names.end()) continue;  // as applyPreset: names the skeleton lacks
      s.doc.jointsDeg[joint] =
          clampToLimits(s.jointLimits[static_cast<std::size_t>(it - s.skeleton.names.begin())], d);
    }
  } else {
    // Blend: slerp each named joint's rotation from the current one towards the preset's, then
    // back to angles in the joint's frame.
    const SkeletonPose current = poseFromAngles(s.skeleton, s.jointLimits, s.doc.jointsDeg);
    const SkeletonPose blended = applyPreset(s.skeleton, s.jointLimits, *p, current, amount);
    for (const auto& entry : p->jointsDeg) {
      const auto it = std::find(s.skeleton.names.begin(), s.skeleton.names.end(), entry.first);
      if (it == s.skeleton.names.end()) continue;
      const auto j = static_cast<std::size_t>(it - s.skeleton.names.begin());
      s.doc.jointsDeg[entry.first] =
          clampToLimits(s.jointLimits[j], anglesFromRotation(s.jointLimits[j], blended.local[j]));
    }
  }
  changed(s);
  commit(s);
}

std::map<std::string, Eigen::Vector3d> mirroredAngles(
    const std::map<std::string, Eigen::Vector3d>& degrees, const std::vector<std::string>& names) {
  const std::vector<int> partner = jointMirrorMap(names);
  std::map<std::string, Eigen::Vector3d> out;
  for (const auto& [name, d] : degrees) {
    const auto it = std::find(names.begin(), names.end(), name);
    if (it == names.end()) continue;
    const auto j = static_cast<std::size_t>(it - names.begin());
    const int p = partner[j];
    if (p != static_cast<int>(j))
      out[names[static_cast<std::size_t>(p)]] = d;  // the same numbers, mirrored (header)
    else
      out[name] = Eigen::Vector3d(d.x(), -d.y(), -d.z());
  }
  return out;
}

void mirrorPose(EditorState& s, const std::string& mode) {
  if (mode != "pose" && mode != "left_to_right" && mode != "right_to_left")
    throw Error("mirror '" + mode + "': expected pose, left_to_right or right_to_left");
  requireRig(s);
  const std::vector<std::string>& names = s.skeleton.names;
  if (s.doc.jointsDeg.empty()) {
    if (mode != "pose") throw Error("copying a side needs a pose by joints; rotate a joint first");
    // A pose of beta alone: through the components (core/solve/pose_mirror.h).
    if (!s.betaMirror)
      s.betaMirror = std::make_shared<BetaMirror>(*s.model, mirrorMap(s.rig->mesh.V));
    s.doc.params = s.betaMirror->mirror(s.doc.params);
  } else if (mode == "pose") {
    s.doc.jointsDeg = mirroredAngles(s.doc.jointsDeg, names);
    s.doc.rootOffset_m.x() = -s.doc.rootOffset_m.x();
  } else {
    // Copy one side onto the other: the target side's joints take their partners' angles (the
    // same numbers are the mirror image); the source side and the midline keep theirs.
    const char* from = mode == "left_to_right" ? "_l" : "_r";
    std::map<std::string, Eigen::Vector3d> out;
    for (const auto& [name, d] : s.doc.jointsDeg) {
      const auto j = static_cast<std::size_t>(jointIndex(s, name));
      if (s.jointMirror[j] == static_cast<int>(j) || endsWith(name, from)) out[name] = d;
    }
    for (const auto& [name, d] : s.doc.jointsDeg) {
      const auto j = static_cast<std::size_t>(jointIndex(s, name));
      const int p = s.jointMirror[j];
      if (p != static_cast<int>(j) && endsWith(name, from))
        out[names[static_cast<std::size_t>(p)]] = d;
    }
    s.doc.jointsDeg = std::move(out);
  }
  changed(s);
  commit(s);
}

std::string savePoseToLibrary(EditorState& s, const std::string& name) {
  if (name.empty()) throw Error("a pose needs a name");
  if (s.doc.jointsDeg.empty())
    throw Error("'" + name + "': the body is not posed by joints, nothing to save as a pose");
  PosePreset p;
  p.name = name;
  p.category = "user";
  p.jointsDeg = s.doc.jointsDeg;
  if (s.model && s.V.rows() == s.model->numVertices()) {
    // The thumbnail first, so the pose file never names a picture that is not there.
    const std::filesystem::path file(userPosePath(s.poseFolder, name));
    p.thumbnail = file.stem().string() + ".png";
    RenderView view;
    view.width = 160;
    view.height = 240;
    view.yaw_rad = -s.camera.yaw_rad;
    std::error_code ec;  // a folder that cannot be made: writePng names the file
    std::filesystem::create_directories(file.parent_path(), ec);
    writePng((file.parent_path() / p.thumbnail).string(), renderMesh(s.V, s.model->faces, view));
  }
  const std::string path = saveUserPose(s.poseFolder, p);
  auto it = std::find_if(s.poseLibrary.presets.begin(), s.poseLibrary.presets.end(),
                         [&](const PosePreset& q) { return q.name == name; });
  if (it != s.poseLibrary.presets.end())
    *it = p;
  else
    s.poseLibrary.presets.push_back(p);
  return path;
}

}  // namespace panoman::editor
