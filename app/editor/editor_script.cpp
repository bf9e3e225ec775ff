#include "app/editor/editor_script.h"

#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include "core/base/error.h"
#include "core/base/message_text.h"
#include "core/solve/animation.h"

namespace panoman::editor {

namespace {

struct Checker {
  const std::string& path;
  std::string where;
  [[noreturn]] void fail(const std::string& what) const { throw Error(path + ": " + where + what); }
  void number(const nlohmann::json& a, const char* key) const {
    if (!a.contains(key) || !a[key].is_number()) fail(std::string("needs a number '") + key + "'");
    if (!std::isfinite(a[key].get<double>())) fail(std::string("'") + key + "' is not finite");
  }
  void integer(const nlohmann::json& a, const char* key, long long lo, long long hi) const {
    if (!a.contains(key) || !a[key].is_number_integer())
      fail(std::string("needs an integer '") + key + "'");
    const long long v = a[key].get<long long>();
    if (v < lo || v > hi)
      fail(std::string("'") + key + "' must be in [" + std::to_string(lo) + ", " +
           std::to_string(hi) + "]");
  }
  void string(const nlohmann::json& a, const char* key) const {
    if (!a.contains(key) || !a[key].is_string() || a[key].get<std::string>().empty())
      fail(std::string("needs a non-empty string '") + key + "'");
  }
  void boolean(const nlohmann::json& a, const char* key) const {
    if (!a.contains(key) || !a[key].is_boolean()) fail(std::string("needs true or false for '") + key + "'");
  }
  void numbers(const nlohmann::json& a, const char* key, std::size_t n) const {
    if (!a.contains(key) || !a[key].is_array() || a[key].size() != n)
      fail(std::string("'") + key + "' must be an array of " + std::to_string(n) + " numbers");
    for (const auto& v : a[key])
      if (!v.is_number() || !std::isfinite(v.get<double>()))
        fail(std::string("'") + key + "' must hold finite numbers");
  }
  void strings(const nlohmann::json& a, const char* key) const {
    if (!a.contains(key)) return;
    if (!a[key].is_array()) fail(std::string("'") + key + "' must be an array of strings");
    for (const auto& v : a[key])
      if (!v.is_string() || v.get<std::string>().empty())
        fail(std::string("'") + key + "' must hold non-empty strings");
  }
  void oneOf(const nlohmann::json& a, const char* key, std::set<std::string> allowed) const {
    string(a, key);
    if (!allowed.count(a[key].get<std::string>())) {
      std::string list;
      for (const auto& s : allowed) list += (list.empty() ? "" : ", ") + s;
      fail(std::string("'") + key + "' must be one of " + list);
    }
  }
};

const std::set<std::string> kVerbs = {
    "set", "slider", "pin", "pin_at", "drag", "unpin", "clear_handles", "undo", "redo", "reset",
    "random_shape", "view", "frame", "orbit", "zoom", "wireframe", "grid", "inspect", "save",
    "load", "export", "export_morphs", "screenshot", "wait", "rotate_joint", "select_joint",
    "preset", "mirror", "symmetric", "skeleton", "ik", "save_pose",
    // The timeline (app/editor/timeline.h).
    "load_clip", "wait_clip", "play", "keyframe", "export_animation", "export_rig"};
const std::set<std::string> kArguments = {"value", "to",     "frames", "components",
                                          "poses", "angles", "amount", "xray",
                                          "fps",   "source", "by"};

constexpr long long kMaxVertex = 100000000, kMaxFrames = 100000;

void checkAction(const ScriptAction& a, const Checker& c) {
  const nlohmann::json& j = a.args;
  const std::string& v = a.verb;
  if (v == "set") {
    c.string(j, "set");
    c.number(j, "value");
  } else if (v == "slider") {
    c.string(j, "slider");
    c.number(j, "to");
    c.integer(j, "frames", 1, kMaxFrames);
  } else if (v == "pin" || v == "unpin") {
    c.integer(j, v.c_str(), 0, kMaxVertex);
  } else if (v == "pin_at") {
    c.numbers(j, "pin_at", 2);
  } else if (v == "drag") {
    c.integer(j, "drag", 0, kMaxVertex);
    c.numbers(j, "to", 3);
    c.integer(j, "frames", 1, kMaxFrames);
  } else if (v == "frame" && j["frame"].is_number()) {
    c.integer(j, "frame", 0, kMaxFrames);  // a timeline frame; true frames the view
  } else if (v == "clear_handles" || v == "frame" || v == "wireframe" || v == "grid") {
    c.boolean(j, v.c_str());
  } else if (v == "undo" || v == "redo" || v == "wait") {
    c.integer(j, v.c_str(), 0, kMaxFrames);
  } else if (v == "reset") {
    c.oneOf(j, "reset", {"all", "shape", "body", "face", "hand"});
  } else if (v == "random_shape") {
    c.integer(j, "random_shape", 0, 1LL << 53);
  } else if (v == "view") {
    c.oneOf(j, "view", {"front", "side", "top"});
  } else if (v == "orbit") {
    c.numbers(j, "orbit", 2);
  } else if (v == "zoom") {
    c.number(j, "zoom");
  } else if (v == "inspect") {
    if (!j["inspect"].is_null()) c.string(j, "inspect");
  } else if (v == "save" || v == "load" || v == "export" || v == "screenshot") {
    c.string(j, v.c_str());
    if (v == "export") {
      const std::string f = j["export"].get<std::string>();
      const auto dot = f.rfind('.');
      const std::string ext = dot == std::string::npos ? "" : f.substr(dot);
      if (ext != ".glb" && ext != ".obj") c.fail("'export' must name a .glb or .obj file");
    }
  } else if (v == "rotate_joint") {
    c.string(j, "rotate_joint");
    c.numbers(j, "angles", 3);
    if (j.contains("drag")) c.boolean(j, "drag");
    if (j.contains("frames")) c.integer(j, "frames", 1, kMaxFrames);
  } else if (v == "ik") {
    c.oneOf(j, "ik", {"hand_l", "hand_r", "foot_l", "foot_r", "head", "pelvis"});
    if (j.contains("to") == j.contains("by")) c.fail("'ik' needs exactly one of 'to' and 'by'");
    c.numbers(j, j.contains("to") ? "to" : "by", 3);
    if (j.contains("frames")) c.integer(j, "frames", 1, kMaxFrames);
  } else if (v == "select_joint") {
    if (!j["select_joint"].is_null()) c.string(j, "select_joint");
  } else if (v == "preset") {
    c.string(j, "preset");
    if (j.contains("amount")) {
      c.number(j, "amount");
      const double amount = j["amount"].get<double>();
      if (amount < 0.0 || amount > 1.0) c.fail("'amount' must be in [0, 1]");
    }
  } else if (v == "mirror") {
    c.oneOf(j, "mirror", {"pose", "left_to_right", "right_to_left"});
  } else if (v == "symmetric") {
    c.boolean(j, "symmetric");
  } else if (v == "skeleton") {
    c.boolean(j, "skeleton");
    if (j.contains("xray")) c.boolean(j, "xray");
  } else if (v == "save_pose") {
    c.string(j, "save_pose");
  } else if (v == "load_clip") {
    c.string(j, "load_clip");
    if (j.contains("fps")) {
      c.number(j, "fps");
      if (j["fps"].get<double>() <= 0 || j["fps"].get<double>() > 1000)
        c.fail("'fps' must be in (0, 1000]");
    }
    if (j.contains("frames")) {
      c.string(j, "frames");
      ClipOptions o;
      try {
        parseFrameRange(j["frames"].get<std::string>(), "'frames'", o);
      } catch (const Error& e) {
        c.fail(e.what());
      }
    }
  } else if (v == "wait_clip" || v == "play") {
    c.number(j, v.c_str());
    if (j[v].get<double>() <= 0 || j[v].get<double>() > 3600)
      c.fail("'" + v + "' must be in (0, 3600] seconds");
  } else if (v == "keyframe") {
    c.number(j, "keyframe");
    if (j["keyframe"].get<double>() < 0) c.fail("'keyframe' (a time in seconds) must be >= 0");
  } else if (v == "export_animation" || v == "export_rig") {
    c.string(j, v.c_str());
    const std::string f = j[v].get<std::string>();
    if (f.size() < 4 || f.substr(f.size() - 4) != ".glb")
      c.fail("'" + v + "' must name a .glb file");
    if (j.contains("source")) {
      if (v != "export_animation") c.fail("'source' belongs to export_animation");
      c.oneOf(j, "source", {"clip", "keyframes"});
    }
  } else if (v == "export_morphs") {
    c.string(j, "export_morphs");
    c.strings(j, "components");
    c.strings(j, "poses");
  }
}

}  // namespace

EditorScript parseEditorScript(const std::string& text, const std::string& path) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    throw Error(path + ": not valid JSON (byte " + std::to_string(e.byte) + ")");
  } catch (const nlohmann::json::exception&) {  // out_of_range: a number such as 1e999
    throw Error(path + ": not valid JSON (a number out of the range of a double)");
  }
  if (!j.is_object()) throw Error(path + ": a script must be a JSON object");
  EditorScript s;
  for (const auto& [key, value] : j.items())
    if (key != "window" && key != "actions")
      throw Error(path + ": unknown key '" + messageText(key) + "' (expected \"window\" and \"actions\")");
  if (j.contains("window")) {
    const auto& w = j["window"];
    if (!w.is_array() || w.size() != 2 || !w[0].is_number_integer() || !w[1].is_number_integer())
      throw Error(path + ": 'window' must be [width, height] in pixels");
    // As long long, so that no size outside int wraps into the range (an unsigned beyond
    // LLONG_MAX becomes negative, and is rejected too).
    const long long width = w[0].get<long long>(), height = w[1].get<long long>();
    if (width < 64 || height < 64 || width > 8192 || height > 8192)
      throw Error(path + ": 'window' must be between 64 and 8192 pixels each way");
    s.width_px = static_cast<int>(width);
    s.height_px = static_cast<int>(height);
  }
  if (j.contains("actions")) {
    if (!j["actions"].is_array()) throw Error(path + ": 'actions' must be an array");
    int i = 0;
    for (const auto& a : j["actions"]) {
      Checker c{path, "action " + std::to_string(i) + ": "};
      if (!a.is_object() || a.empty()) c.fail("must be a non-empty object");
      ScriptAction act;
      // "drag" is an action of its own, and rotate_joint's argument (a drag of the joint).
      const bool rotate = a.is_object() && a.contains("rotate_joint");
      for (const auto& [key, value] : a.items()) {
        if (rotate && key == "drag") continue;
        if (kVerbs.count(key)) {
          if (!act.verb.empty()) c.fail("names two actions, '" + act.verb + "' and '" + key + "'");
          act.verb = key;
        } else if (!kArguments.count(key)) {
          c.fail("unknown key '" + messageText(key) + "'");
        }
      }
      if (act.verb.empty()) c.fail("names no action");
      act.args = a;
      act.index = i++;
      checkAction(act, c);
      s.actions.push_back(std::move(act));
    }
  }
  return s;
}

EditorScript readEditorScript(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path + ": cannot read the script");
  std::ostringstream text;
  text << in.rdbuf();
  return parseEditorScript(text.str(), path);
}

}  // namespace panoman::editor
