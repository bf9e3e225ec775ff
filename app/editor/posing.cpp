#include "app/editor/posing.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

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
