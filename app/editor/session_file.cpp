#include "app/editor/session_file.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <utility>

#include "core/base/error.h"
#include "core/base/message_text.h"
#include "core/io/atomic_file.h"
#include "core/model/shape_semantic.h"

namespace panoman::editor {

namespace {

nlohmann::json vectorJson(const Eigen::VectorXd& v) {
  nlohmann::json a = nlohmann::json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) a.push_back(v[i]);
  return a;
}

nlohmann::json pointJson(double x, double y, double z) { return {x, y, z}; }

struct Reader {
  const std::string& path;
  [[noreturn]] void fail(const std::string& where, const std::string& what) const {
    throw Error(path + ": " + where + " " + what);
  }
  double number(const nlohmann::json& v, const std::string& where) const {
    if (!v.is_number()) fail(where, "must be a number");
    const double d = v.get<double>();
    if (!std::isfinite(d)) fail(where, "is not finite");
    return d;
  }
  Eigen::VectorXd vector(const nlohmann::json& v, const std::string& where,
                         Eigen::Index size) const {
    if (!v.is_array()) fail(where, "must be an array of numbers");
    if (static_cast<Eigen::Index>(v.size()) != size)
      fail(where, "has " + std::to_string(v.size()) + " entries, the model has " +
                      std::to_string(size));
    Eigen::VectorXd out(size);
    for (Eigen::Index i = 0; i < size; ++i)
      out[i] = number(v[static_cast<std::size_t>(i)], where + "[" + std::to_string(i) + "]");
    return out;
  }
  const nlohmann::json& member(const nlohmann::json& o, const char* key,
                               const std::string& where) const {
    if (!o.is_object()) fail(where, "must be an object");
    const auto it = o.find(key);
    if (it == o.end()) fail(where, std::string("has no '") + key + "'");
    return *it;
  }
};

}  // namespace

namespace {

/// The file's object without its keyframes (a keyframe's "pose" is one of these too).
nlohmann::json sessionJson(const std::string& path, const SessionFile& s,
                           const PanoManModel& model) {
  nlohmann::json j;
  j["format"] = "panoman-pose";
  j["version"] = 1;
  Eigen::VectorXd alpha = Eigen::VectorXd::Zero(kModelShapeComponents);
  alpha.head(std::min<Eigen::Index>(s.doc.params.alpha.size(), kModelShapeComponents)) =
      s.doc.params.alpha.head(std::min<Eigen::Index>(s.doc.params.alpha.size(),
                                                     kModelShapeComponents));
  j["alpha"] = vectorJson(alpha);
  // The semantic controls and measures of that shape, for people and other tools to read; alpha
  // is what a load uses.
  if (model.semanticMap.rows() > 0) {
    const SemanticShape sem = semanticFromAlpha(model, alpha);
    const Points rest = modelRestShape(model, alpha);
    j["shape"] = {{"gender", sem.gender},
                  {"age_years", sem.ageYears},
                  {"muscle", sem.muscle},
                  {"weight", sem.weight},
                  {"height_cm", bodyHeightCm(rest)},
                  {"weight_kg", bodyWeightKg(rest, model.faces)}};
  }
  for (int g = 0; g < kModelGroups; ++g)
    for (int k = 0; k < kModelKinds; ++k) {
      if (s.doc.params.beta[k][g].size() != model.numComponents(k, g))
        throw Error(path + ": beta." + kModelGroupNames[g] + "." + kModelKindNames[k] +
                    " does not match the model; nothing written");
      j["beta"][kModelGroupNames[g]][kModelKindNames[k]] = vectorJson(s.doc.params.beta[k][g]);
    }
  j["handles"] = nlohmann::json::array();
  for (const EditorHandle& h : s.doc.handles)
    j["handles"].push_back(
        {{"vertex", h.vertex}, {"target", pointJson(h.target.x(), h.target.y(), h.target.z())}});
  if (!s.doc.jointsDeg.empty()) {
    // Posed by joints: the angles are what a load uses (the beta above is the sliders').
    nlohmann::json& jj = j["joints"];
    for (const auto& [name, d] : s.doc.jointsDeg) jj[name] = pointJson(d.x(), d.y(), d.z());
    const Eigen::Vector3d& t = s.doc.rootOffset_m;
    if (!t.isZero(0)) j["root_offset_m"] = pointJson(t.x(), t.y(), t.z());
  }
  if (s.camera) {
    const render::OrbitCamera& c = *s.camera;
    j["camera"] = {{"target", pointJson(c.target.x, c.target.y, c.target.z)},
                   {"distance_m", c.distance_m},
                   {"yaw_rad", c.yaw_rad},
                   {"pitch_rad", c.pitch_rad},
                   {"fov_y_rad", c.fovY_rad}};
  }
  return j;
}

SessionFile parseSessionJson(const nlohmann::json& j, const std::string& path,
                             const PanoManModel& model);

}  // namespace

void saveSession(const std::string& path, const SessionFile& s, const PanoManModel& model) {
  nlohmann::json j = sessionJson(path, s, model);
  // The timeline's keyframes (issue 20): each its time and its document, as the file's own
  // fields. Absent when there are none, so files without keyframes read as before.
  if (!s.keyframes.empty()) {
    j["keyframes"] = nlohmann::json::array();
    for (const Keyframe& k : s.keyframes) {
      SessionFile pose;
      pose.doc = k.doc;
      nlohmann::json p = sessionJson(path, pose, model);
      p.erase("format");
      p.erase("version");
      p.erase("shape");
      j["keyframes"].push_back({{"time_s", k.time_s}, {"pose", p}});
    }
  }
  writeFileAtomically(path, j.dump(1) + "\n");
}

SessionFile loadSession(const std::string& path, const PanoManModel& model) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path + ": cannot read the pose file");
  std::ostringstream text;
  text << in.rdbuf();
  return parseSession(std::move(text).str(), path, model);
}

SessionFile parseSession(const std::string& text, const std::string& path,
                         const PanoManModel& model) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    throw Error(path + ": not valid JSON (byte " + std::to_string(e.byte) + ")");
  } catch (const nlohmann::json::exception&) {  // out_of_range: a number such as 1e999
    throw Error(path + ": not valid JSON (a number out of the range of a double)");
  }
  SessionFile s = parseSessionJson(j, path, model);
  if (j.contains("keyframes")) {
    const Reader r{path};
    const nlohmann::json& ks = j["keyframes"];
    if (!ks.is_array()) r.fail("'keyframes'", "must be an array");
    for (std::size_t i = 0; i < ks.size(); ++i) {
      const std::string where = "keyframe " + std::to_string(i);
      const double time = r.number(r.member(ks[i], "time_s", where), where + " 'time_s'");
      const nlohmann::json& pose = r.member(ks[i], "pose", where);
      if (pose.is_object() && pose.contains("keyframes")) r.fail(where, "holds keyframes");
      if (time < 0) r.fail(where + " 'time_s'", "must be >= 0");
      Keyframe k{time, parseSessionJson(pose, path + ": " + where, model).doc};
      for (const Keyframe& o : s.keyframes)
        if (std::abs(o.time_s - time) < kKeyframeTimeEpsilon_s)
          r.fail(where, "repeats the time of another keyframe");
      insertKeyframe(s.keyframes, std::move(k));
    }
  }
  return s;
}

namespace {

SessionFile parseSessionJson(const nlohmann::json& j, const std::string& path,
                             const PanoManModel& model) {
  const Reader r{path};
  if (!j.is_object()) r.fail("the file", "must hold a JSON object");
  if (j.contains("format") && j["format"] != "panoman-pose")
    r.fail("'format'", "is not \"panoman-pose\"");
  if (j.contains("version") && (!j["version"].is_number_integer() || j["version"] != 1))
    r.fail("'version'", "is not 1 (the version this editor reads)");
  SessionFile s;
  s.doc.params = neutralParams(model);
  s.doc.params.alpha = r.vector(r.member(j, "alpha", "the file"), "'alpha'", kModelShapeComponents);
  if (j.contains("shape")) {  // written for reading; checked, not used (alpha decides)
    const nlohmann::json& sh = j["shape"];
    if (!sh.is_object()) r.fail("'shape'", "must be an object");
    for (const auto& [key, value] : sh.items()) r.number(value, "'shape." + key + "'");
  }
  const nlohmann::json& beta = r.member(j, "beta", "the file");
  for (int g = 0; g < kModelGroups; ++g) {
    const std::string gw = std::string("'beta.") + kModelGroupNames[g] + "'";
    const nlohmann::json& group = r.member(beta, kModelGroupNames[g], "'beta'");
    for (int k = 0; k < kModelKinds; ++k)
      s.doc.params.beta[k][g] =
          r.vector(r.member(group, kModelKindNames[k], gw),
                   std::string("'beta.") + kModelGroupNames[g] + "." + kModelKindNames[k] + "'",
                   model.numComponents(k, g));
  }
  if (j.contains("handles")) {
    const nlohmann::json& hs = j["handles"];
    if (!hs.is_array()) r.fail("'handles'", "must be an array");
    for (std::size_t i = 0; i < hs.size(); ++i) {
      const std::string where = "handle " + std::to_string(i);
      const nlohmann::json& v = r.member(hs[i], "vertex", where);
      if (!v.is_number_integer()) r.fail(where, "'vertex' must be an integer");
      const long long vi = v.get<long long>();
      if (vi < 0 || vi >= model.numVertices())
        r.fail(where, "vertex " + std::to_string(vi) + " is out of range [0, " +
                          std::to_string(model.numVertices()) + ")");
      const Eigen::VectorXd t = r.vector(r.member(hs[i], "target", where), where + " 'target'", 3);
      for (const EditorHandle& h : s.doc.handles)
        if (h.vertex == vi) r.fail(where, "repeats vertex " + std::to_string(vi));
      s.doc.handles.push_back({static_cast<int>(vi), Eigen::Vector3d(t[0], t[1], t[2])});
    }
  }
  if (j.contains("joints")) {  // absent in files of editors before issue 19: not posed by joints
    const nlohmann::json& js = j["joints"];
    if (!js.is_object()) r.fail("'joints'", "must be an object of joint name: [x, y, z] degrees");
    for (const auto& [name, value] : js.items()) {
      const std::string where = "'joints." + messageText(name) + "'";
      if (std::find(model.jointNames.begin(), model.jointNames.end(), name) ==
          model.jointNames.end())
        r.fail(where, "is not a joint of the model");
      const Eigen::VectorXd d = r.vector(value, where, 3);
      if (d.cwiseAbs().maxCoeff() > 360.0) r.fail(where, "has an angle beyond 360 degrees");
      s.doc.jointsDeg[name] = Eigen::Vector3d(d[0], d[1], d[2]);
    }
  }
  if (j.contains("root_offset_m")) {  // the pelvis handle's move of a pose by joints
    if (s.doc.jointsDeg.empty()) r.fail("'root_offset_m'", "needs 'joints' (a pose by joints)");
    const Eigen::VectorXd t = r.vector(j["root_offset_m"], "'root_offset_m'", 3);
    if (t.cwiseAbs().maxCoeff() > 100.0) r.fail("'root_offset_m'", "is beyond 100 m");
    s.doc.rootOffset_m = Eigen::Vector3d(t[0], t[1], t[2]);
  }
  if (j.contains("camera")) {
    const nlohmann::json& c = j["camera"];
    render::OrbitCamera cam;
    const Eigen::VectorXd t = r.vector(r.member(c, "target", "'camera'"), "'camera.target'", 3);
    cam.target = {t[0], t[1], t[2]};
    cam.distance_m = r.number(r.member(c, "distance_m", "'camera'"), "'camera.distance_m'");
    cam.yaw_rad = r.number(r.member(c, "yaw_rad", "'camera'"), "'camera.yaw_rad'");
    cam.pitch_rad = r.number(r.member(c, "pitch_rad", "'camera'"), "'camera.pitch_rad'");
    cam.fovY_rad = r.number(r.member(c, "fov_y_rad", "'camera'"), "'camera.fov_y_rad'");
    if (cam.distance_m <= 0) r.fail("'camera.distance_m'", "must be positive");
    if (cam.fovY_rad <= 0 || cam.fovY_rad >= 3.1) r.fail("'camera.fov_y_rad'", "must be in (0, 3.1)");
    if (std::abs(cam.pitch_rad) > 1.5707963) r.fail("'camera.pitch_rad'", "must be within +-pi/2");
    s.camera = cam;
  }
  return s;
}

}  // namespace

}  // namespace panoman::editor
