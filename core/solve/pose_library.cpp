#include "core/solve/pose_library.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "core/base/error.h"
#include "core/base/message_text.h"
#include "core/io/atomic_file.h"
#include "core/io/bvh.h"
#include "core/io/file_bytes.h"
#include "core/rig/fold_free.h"
#include "core/rig/pose_sampler.h"
#include "core/rig/retarget.h"
#include "core/rig/skeleton.h"

namespace panoman {
namespace fs = std::filesystem;

namespace {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

constexpr std::size_t kMaxNameBytes = 200;

bool startsWith(const std::string& s, const char* p) { return s.rfind(p, 0) == 0; }

bool isFinger(const std::string& n) {
  for (const char* f : {"thumb", "index", "middle", "ring", "pinky"})
    if (startsWith(n, f)) return true;
  return false;
}

int jointIndex(const Joints& joints, const std::string& name) {
  const auto it = std::find(joints.names.begin(), joints.names.end(), name);
  return it == joints.names.end() ? -1 : static_cast<int>(it - joints.names.begin());
}

/// Turns joint j so that its bone to `child` points along `dir` (world), its parent as posed.
void aim(const Joints& joints, SkeletonPose& pose, int j, int child, const Vec3& dir) {
  std::vector<Mat3> R;
  std::vector<Vec3> t;
  skeletonTransforms(joints, pose, R, t);
  const int p = joints.parents[static_cast<std::size_t>(j)];
  const Mat3 Rp = p >= 0 ? R[static_cast<std::size_t>(p)] : Mat3::Identity();
  const Vec3 bone = (joints.rest.row(child) - joints.rest.row(j)).transpose().normalized();
  const Mat3 Q = Eigen::Quaterniond::FromTwoVectors(Rp * bone, dir.normalized()).toRotationMatrix();
  // R_p local a = Q R_p a: local = R_p^T Q R_p (local rotations are in rest-world axes).
  pose.local[static_cast<std::size_t>(j)] = Rp.transpose() * Q * Rp;
}

/// A body preset: every joint but the root and the fingers, from `pose`.
PosePreset bodyPreset(const std::string& name, const std::string& category, const Joints& joints,
                      const std::vector<JointAxes>& axes, const SkeletonPose& pose,
                      bool withFingers = false) {
  PosePreset p;
  p.name = name;
  p.category = category;
  for (std::size_t j = 1; j < joints.names.size(); ++j)
    if (withFingers || !isFinger(joints.names[j]))
      p.jointsDeg[joints.names[j]] = anglesFromRotation(axes[j], pose.local[j]);
  return p;
}

SkeletonPose restPose(const Joints& joints) {
  SkeletonPose pose;
  pose.local.assign(joints.names.size(), Mat3::Identity());
  return pose;
}

SkeletonPose withAngles(const Joints& joints, const std::vector<JointAxes>& axes,
                        const std::map<std::string, Vec3>& degrees, SkeletonPose pose) {
  return poseFromAngles(joints, axes, degrees, pose);
}

std::string bvhTitle(const std::string& file) { return fs::path(file).stem().string(); }

/// A recorded pose toned where the template's own skinning of it folds (makeFoldFree, as
/// `animate` tones a clip): a pose from another body presses our arms into our wider chest.
SkeletonPose toned(const TemplateRig& rig, SkeletonPose pose, bool tone) {
  if (!tone) return pose;
  std::vector<SkeletonPose> one{std::move(pose)};
  makeFoldFree(one, rig.topo, rig.mesh.V, rig.skin);
  return std::move(one.front());
}

void addClip(PoseLibrary& lib, const TemplateRig& rig, const std::vector<JointAxes>& axes,
             const std::string& path, int frames, bool tone) {
  const Joints& joints = rig.skin.joints;
  if (!fs::exists(path)) return;
  BvhReadOptions ro;
  ro.keepRowsBeyondFrameCount = true;  // Boxing_Toes.bvh holds one row more than it declares
  const BvhMotion motion = readBvh(path, ro);
  const Retargeter retarget(motion, joints, retargetMapFor(motion, path), path);
  const int n = std::max(1, std::min(frames, motion.frameCount()));
  for (int i = 0; i < n; ++i) {
    // Evenly spread, away from the clip's ends (often a T-pose calibration).
    const int frame =
        static_cast<int>((static_cast<long long>(2 * i + 1) * motion.frameCount()) / (2 * n));
    lib.presets.push_back(bodyPreset(bvhTitle(path) + " frame " + std::to_string(frame), "mocap",
                                     joints, axes, toned(rig, retarget.pose(frame), tone)));
  }
}

void addMakeHumanPose(PoseLibrary& lib, const TemplateRig& rig, const std::vector<JointAxes>& axes,
                      const std::string& path, const std::string& name, bool tone) {
  const Joints& joints = rig.skin.joints;
  if (!fs::exists(path)) return;
  const BvhMotion motion = readBvh(path);
  const Retargeter retarget(motion, joints, retargetMapFor(motion, path), path, bvhAxesFor(motion));
  lib.presets.push_back(
      bodyPreset(name, "rest", joints, axes, toned(rig, retarget.pose(0), tone), true));
}

Error presetError(const std::string& source, const std::string& what) {
  return Error(source + ": " + what);
}

}  // namespace

const PosePreset* PoseLibrary::find(const std::string& name) const {
  for (const PosePreset& p : presets)
    if (p.name == name) return &p;
  return nullptr;
}

PoseLibrary builtinPoseLibrary(const TemplateRig& rig, const BuiltinPoseOptions& o) {
  const Joints& joints = rig.skin.joints;
  const std::vector<JointAxes> axes = jointAxes(joints);
  const std::vector<JointFrame> frames = anatomicalFrames(joints);
  const std::string assets = o.assetsDir.empty() ? defaultAssetsDir() : o.assetsDir;
  auto J = [&](const char* name) {
    const int j = jointIndex(joints, name);
    if (j < 0) throw Error(std::string("pose library: the skeleton has no joint ") + name);
    return j;
  };
  PoseLibrary lib;
  const SkeletonPose rest = restPose(joints);
  lib.presets.push_back(bodyPreset("A-pose (rest)", "rest", joints, axes, rest, true));

  // T-pose: upper arms and forearms aimed straight out sideways.
  SkeletonPose t = rest;
  for (const auto& [s, x] : {std::pair{"_l", 1.0}, std::pair{"_r", -1.0}}) {
    const std::string side = s;
    const int sh = J(("shoulder" + side).c_str()), el = J(("elbow" + side).c_str()),
              wr = J(("wrist" + side).c_str());
    aim(joints, t, sh, el, Vec3(x, 0, 0));
    aim(joints, t, el, wr, Vec3(x, 0, 0));
  }
  lib.presets.push_back(bodyPreset("T-pose", "rest", joints, axes, t));
  addMakeHumanPose(lib, rig, axes, assets + "/makehuman/poses/tpose.bvh", "MakeHuman T-pose",
                   o.toneFolds);
  addMakeHumanPose(lib, rig, axes, assets + "/makehuman/poses/benchmark.bvh", "MakeHuman benchmark",
                   o.toneFolds);

  // Poses made with the joints (angles in the joint frames, README "Posing by joints").
  const SkeletonPose sitting = withAngles(joints, axes,
                                          {{"hip_l", {-88, 0, 4}},
                                           {"hip_r", {-88, 0, 4}},
                                           {"knee_l", {88, 0, 0}},
                                           {"knee_r", {88, 0, 0}},
                                           {"spine1", {6, 0, 0}},
                                           {"neck", {8, 0, 0}},
                                           {"elbow_l", {35, 0, 0}},
                                           {"elbow_r", {35, 0, 0}}},
                                          rest);
  lib.presets.push_back(bodyPreset("sitting", "body", joints, axes, sitting));
  const SkeletonPose kneeling = withAngles(joints, axes,
                                           {{"hip_l", {-5, 0, 0}},
                                            {"hip_r", {-5, 0, 0}},
                                            {"knee_l", {95, 0, 0}},
                                            {"knee_r", {95, 0, 0}},
                                            {"ankle_l", {40, 0, 0}},
                                            {"ankle_r", {40, 0, 0}},
                                            {"spine2", {5, 0, 0}},
                                            {"head", {10, 0, 0}}},
                                           rest);
  lib.presets.push_back(bodyPreset("kneeling", "body", joints, axes, kneeling));
  SkeletonPose reaching =
      withAngles(joints, axes, {{"spine2", {10, 0, 0}}, {"spine3", {5, -10, 0}}}, rest);
  aim(joints, reaching, J("shoulder_r"), J("elbow_r"), Vec3(-0.15, 0.55, 1.0));
  aim(joints, reaching, J("elbow_r"), J("wrist_r"), Vec3(-0.15, 0.55, 1.0));
  reaching = withAngles(joints, axes, {{"neck", {-10, 0, 0}}, {"hip_l", {15, 0, 0}}}, reaching);
  lib.presets.push_back(bodyPreset("reaching", "body", joints, axes, reaching));
  const SkeletonPose contrapposto = withAngles(joints, axes,
                                               {{"hip_l", {-12, 0, -6}},
                                                {"knee_l", {22, 0, 0}},
                                                {"ankle_l", {8, 0, 0}},
                                                {"hip_r", {0, 0, 4}},
                                                {"spine1", {0, 0, 5}},
                                                {"spine3", {0, 8, -6}},
                                                {"neck", {0, 0, 5}},
                                                {"head", {5, -15, 4}},
                                                {"elbow_l", {15, 0, 0}},
                                                {"elbow_r", {25, 0, 0}}},
                                               rest);
  lib.presets.push_back(bodyPreset("contrapposto", "body", joints, axes, contrapposto));

  addClip(lib, rig, axes, o.bvhDir + "/01_01.bvh", o.framesPerClip, o.toneFolds);
  addClip(lib, rig, axes, o.bvhDir + "/Boxing_Toes.bvh", o.framesPerClip, o.toneFolds);

  // The hand gestures, per hand.
  for (const std::string g : {"fist", "point", "pinch", "ok", "spread", "relaxed"})
    for (const auto& [side, word] : {std::pair{"_l", "left"}, std::pair{"_r", "right"}}) {
      const SkeletonPose pose = handGesture(joints, frames, g, side);
      PosePreset p;
      p.name = g + " (" + word + " hand)";
      p.category = "hand";
      for (std::size_t j = 0; j < joints.names.size(); ++j)
        if (isFinger(joints.names[j]) && joints.names[j].size() > 2 &&
            joints.names[j].substr(joints.names[j].size() - 2) == side)
          p.jointsDeg[joints.names[j]] = anglesFromRotation(axes[j], pose.local[j]);
      lib.presets.push_back(p);
    }
  return lib;
}

void addBetaPresets(PoseLibrary& library, const std::vector<BetaPreset>& presets) {
  for (const BetaPreset& b : presets) {
    PosePreset p;
    p.name = b.name;
    p.category = "face";
    p.betaPreset = b;
    auto& list = library.presets;
    list.erase(std::remove_if(list.begin(), list.end(),
                              [&](const PosePreset& q) { return q.name == p.name; }),
               list.end());
    list.push_back(std::move(p));
  }
}

SkeletonPose applyPreset(const Joints& joints, const std::vector<JointAxes>& axes,
                         const PosePreset& preset, const SkeletonPose& current, double amount) {
  SkeletonPose out = current;
  if (out.local.empty()) out.local.assign(joints.names.size(), Mat3::Identity());
  const double t = std::clamp(amount, 0.0, 1.0);
  for (const auto& [name, degrees] : preset.jointsDeg) {
    const int j = jointIndex(joints, name);
    if (j < 0 || static_cast<std::size_t>(j) >= out.local.size()) continue;
    const auto ju = static_cast<std::size_t>(j);
    const Eigen::Quaterniond from(out.local[ju]),
        to(rotationFromAngles(axes[ju], clampToLimits(axes[ju], degrees)));
    out.local[ju] = from.slerp(t, to).toRotationMatrix();
  }
  return out;
}

PosePreset presetFromPose(const std::string& name, const std::string& category,
                          const Joints& joints, const std::vector<JointAxes>& axes,
                          const SkeletonPose& pose) {
  return bodyPreset(name, category, joints, axes, pose, true);
}

PosePreset parsePosePreset(std::string_view text, const std::string& source) {
  nlohmann::json doc;
  try {
    doc = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    std::string what = e.what();
    std::replace(what.begin(), what.end(), '\n', ' ');
    throw presetError(source, "not JSON (" + what + ")");
  }
  if (!doc.is_object()) throw presetError(source, "not a JSON object");
  for (const auto& [key, value] : doc.items())
    if (key != "format" && key != "version" && key != "name" && key != "category" &&
        key != "joints" && key != "thumbnail")
      throw presetError(source, "unknown key '" + messageText(key) + "'");
  if (!doc.contains("format") || doc["format"] != "panoman-pose-preset")
    throw presetError(source, "\"format\" is not \"panoman-pose-preset\"");
  if (!doc.contains("version") || !doc["version"].is_number_integer() || doc["version"] != 1)
    throw presetError(source, "\"version\" must be 1");
  PosePreset p;
  if (!doc.contains("name") || !doc["name"].is_string() || doc["name"].get<std::string>().empty())
    throw presetError(source, "\"name\" must be a non-empty string");
  p.name = doc["name"].get<std::string>();
  if (p.name.size() > kMaxNameBytes) throw presetError(source, "\"name\" is longer than 200 bytes");
  if (doc.contains("category")) {
    if (!doc["category"].is_string()) throw presetError(source, "\"category\" must be a string");
    p.category = doc["category"].get<std::string>();
  }
  if (doc.contains("thumbnail")) {
    if (!doc["thumbnail"].is_string()) throw presetError(source, "\"thumbnail\" must be a string");
    p.thumbnail = doc["thumbnail"].get<std::string>();
    const bool plain = p.thumbnail.size() > 4 && p.thumbnail.size() <= kMaxNameBytes &&
                       p.thumbnail.find_first_of("/\\") == std::string::npos &&
                       p.thumbnail != ".." &&
                       p.thumbnail.compare(p.thumbnail.size() - 4, 4, ".png") == 0;
    if (!plain) throw presetError(source, "\"thumbnail\" must be a .png file name in the folder");
  }
  if (!doc.contains("joints") || !doc["joints"].is_object())
    throw presetError(source, "\"joints\" must be an object of joint angles");
  for (const auto& [name, value] : doc["joints"].items()) {
    if (std::find(std::begin(kTemplateJointNames), std::end(kTemplateJointNames), name) ==
        std::end(kTemplateJointNames))
      throw presetError(source, "joints: unknown joint '" + messageText(name) + "'");
    if (!value.is_array() || value.size() != 3)
      throw presetError(source, "joints: " + name + ": expected [x, y, z] in degrees");
    Vec3 d;
    for (int k = 0; k < 3; ++k) {
      if (!value[static_cast<std::size_t>(k)].is_number())
        throw presetError(source, "joints: " + name + ": expected [x, y, z] in degrees");
      d[k] = value[static_cast<std::size_t>(k)].get<double>();
      if (!std::isfinite(d[k]))
        throw presetError(source, "joints: " + name + ": angles must be finite");
    }
    p.jointsDeg[name] = d;
  }
  p.category = p.category.empty() ? "user" : p.category;
  return p;
}

std::string posePresetText(const PosePreset& p) {
  nlohmann::json j = {{"format", "panoman-pose-preset"}, {"version", 1}, {"name", p.name}};
  if (!p.category.empty()) j["category"] = p.category;
  if (!p.thumbnail.empty()) j["thumbnail"] = p.thumbnail;
  nlohmann::json joints = nlohmann::json::object();
  for (const auto& [name, d] : p.jointsDeg) joints[name] = {d.x(), d.y(), d.z()};
  j["joints"] = joints;
  std::string text = j.dump(2) + "\n";
  parsePosePreset(text, "preset '" + p.name + "'");  // never write what cannot be read back
  return text;
}

std::string userPoseFolder() {
  if (const char* env = std::getenv("PANOMAN_POSES"); env && *env) return env;
  const char* home = std::getenv("HOME");
  return std::string(home && *home ? home : ".") + "/.local/share/panoman/poses";
}

std::string userPosePath(const std::string& folder, const std::string& name) {
  std::string file = name;
  for (char& c : file)
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-' && c != '_') c = '_';
  return (fs::path(folder) / (file + ".json")).string();
}

std::string saveUserPose(const std::string& folder, const PosePreset& preset) {
  const std::string text = posePresetText(preset);
  std::error_code ec;
  fs::create_directories(folder, ec);
  if (ec) throw Error(folder + ": cannot create the pose folder (" + ec.message() + ")");
  const std::string path = userPosePath(folder, preset.name);
  writeFileAtomically(path, text);
  return path;
}

void addUserPoses(PoseLibrary& library, const std::string& folder) {
  std::error_code ec;
  if (!fs::is_directory(folder, ec)) return;
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(folder, ec))
    if (e.path().extension() == ".json") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  for (const fs::path& f : files) {
    PosePreset p = parsePosePreset(readFileBytes(f.string(), "a pose preset file"), f.string());
    p.category = "user";
    auto& list = library.presets;
    list.erase(std::remove_if(list.begin(), list.end(),
                              [&](const PosePreset& q) { return q.name == p.name; }),
               list.end());
    list.push_back(std::move(p));
  }
}

}  // namespace panoman
