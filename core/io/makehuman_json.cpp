// The JSON formats of MakeHuman: .mhskel, .mhw, modeling_modifiers.json (core/io/makehuman.h).
#include <algorithm>
#include <cmath>
#include <set>
#include <vector>

#include "core/base/error.h"
#include "core/io/file_bytes.h"
#include "core/io/makehuman.h"
#include "core/io/mh_json.h"
#include "core/base/message_text.h"

namespace panoman {

using Json = nlohmann::ordered_json;

Json parseStrictJson(std::string_view text, const std::string& source) {
  std::vector<std::set<std::string>> keys;  // keys seen in each open object
  std::string duplicate;
  const Json::parser_callback_t check = [&](int, Json::parse_event_t event, Json& parsed) {
    if (event == Json::parse_event_t::object_start) keys.emplace_back();
    else if (event == Json::parse_event_t::object_end && !keys.empty()) keys.pop_back();
    else if (event == Json::parse_event_t::key && !keys.empty() && duplicate.empty() &&
             !keys.back().insert(parsed.get<std::string>()).second) {
      duplicate = parsed.get<std::string>();
    }
    return true;
  };
  Json j;
  try {
    j = Json::parse(text.begin(), text.end(), check);
  } catch (const Json::exception& e) {
    throw Error(source + ": not valid JSON: " + messageText(e.what(), 160));
  }
  if (!duplicate.empty()) {
    throw Error(source + ": key '" + messageText(duplicate) + "' appears twice in one object");
  }
  return j;
}

namespace {

/// `where` (a path inside the file, e.g. "bones.spine01") for messages.
std::string at(const std::string& source, const std::string& where) {
  return source + ": " + messageText(where, 96);
}

const Json& member(const Json& object, const char* key, const std::string& source,
                   const std::string& where) {
  const auto it = object.find(key);
  if (it == object.end()) throw Error(at(source, where) + ": missing key '" + key + "'");
  return *it;
}

void requireObject(const Json& j, const std::string& source, const std::string& where) {
  if (!j.is_object()) throw Error(at(source, where) + ": expected an object, found " + j.type_name());
}

void requireArray(const Json& j, const std::string& source, const std::string& where) {
  if (!j.is_array()) throw Error(at(source, where) + ": expected an array, found " + j.type_name());
}

std::string stringOf(const Json& j, const std::string& source, const std::string& where) {
  if (!j.is_string()) throw Error(at(source, where) + ": expected a string, found " + j.type_name());
  return j.get<std::string>();
}

/// A string, or "" for null.
std::string optionalString(const Json& object, const char* key, const std::string& source,
                           const std::string& where) {
  const auto it = object.find(key);
  if (it == object.end() || it->is_null()) return {};
  return stringOf(*it, source, where + "." + key);
}

int vertexOf(const Json& j, int vertexCount, const std::string& source, const std::string& where) {
  if (!j.is_number_integer()) {
    throw Error(at(source, where) + ": vertex index must be an integer, found " + j.dump().substr(0, 32));
  }
  const auto v = j.get<long long>();
  if (v < 0) throw Error(at(source, where) + ": vertex index " + std::to_string(v) + " is negative");
  if ((vertexCount >= 0 && v >= vertexCount) || v > INT32_MAX) {
    throw Error(at(source, where) + ": vertex index " + std::to_string(v) +
                " is out of range (the mesh has " + std::to_string(vertexCount) + " vertices)");
  }
  return static_cast<int>(v);
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// .mhskel

int MhSkeleton::boneIndex(std::string_view boneName) const {
  for (std::size_t b = 0; b < bones.size(); ++b) {
    if (bones[b].name == boneName) return static_cast<int>(b);
  }
  return -1;
}

Eigen::Vector3d MhSkeleton::jointPosition(const std::string& jointName, const Points& V) const {
  const auto it = joints.find(jointName);
  if (it == joints.end()) throw Error("MakeHuman skeleton: no joint '" + messageText(jointName) + "'");
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (const int v : it->second) {
    if (v < 0 || v >= V.rows()) {
      throw Error("MakeHuman skeleton: joint '" + messageText(jointName) + "' names vertex " +
                  std::to_string(v) + ", outside the mesh's " + std::to_string(V.rows()));
    }
    sum += V.row(v).transpose();
  }
  return sum / static_cast<double>(it->second.size());
}

MhSkeleton parseMhSkeleton(std::string_view text, const std::string& source, int vertexCount) {
  const Json j = parseStrictJson(text, source);
  requireObject(j, source, "the top level");
  MhSkeleton s;
  s.name = optionalString(j, "name", source, "the top level");
  s.weightsFile = optionalString(j, "weights_file", source, "the top level");
  if (const auto it = j.find("version"); it != j.end()) {
    if (!it->is_number_integer()) throw Error(at(source, "version") + ": expected an integer");
    s.version = static_cast<int>(std::clamp<long long>(it->get<long long>(), INT32_MIN, INT32_MAX));
  }
  const Json& joints = member(j, "joints", source, "the top level");
  requireObject(joints, source, "joints");
  for (const auto& [name, list] : joints.items()) {
    const std::string where = "joints." + name;
    requireArray(list, source, where);
    if (list.empty()) throw Error(at(source, where) + ": a joint needs at least one vertex");
    std::vector<int> vs;
    for (const Json& v : list) vs.push_back(vertexOf(v, vertexCount, source, where));
    s.joints.emplace(name, std::move(vs));
  }
  const auto requireJoint = [&](const std::string& name, const std::string& where) {
    if (!s.joints.contains(name)) {
      throw Error(at(source, where) + ": joint '" + messageText(name) + "' is not in \"joints\"");
    }
  };
  if (const auto it = j.find("planes"); it != j.end()) {
    requireObject(*it, source, "planes");
    for (const auto& [name, list] : it->items()) {
      const std::string where = "planes." + name;
      requireArray(list, source, where);
      if (list.size() != 3) throw Error(at(source, where) + ": a plane needs 3 joint names");
      std::array<std::string, 3> p;
      for (int k = 0; k < 3; ++k) {
        p[k] = stringOf(list[k], source, where);
        requireJoint(p[k], where);
      }
      s.planes.emplace(name, std::move(p));
    }
  }
  const Json& bones = member(j, "bones", source, "the top level");
  requireObject(bones, source, "bones");
  if (bones.empty()) throw Error(at(source, "bones") + ": the skeleton has no bones");
  for (const auto& [name, b] : bones.items()) {
    const std::string where = "bones." + name;
    requireObject(b, source, where);
    for (const auto& [key, value] : b.items()) {
      if (key != "head" && key != "tail" && key != "parent" && key != "rotation_plane" &&
          key != "reference" && key != "inherit_rotation" && key != "roll") {
        throw Error(at(source, where) + ": unknown key '" + messageText(key) + "'");
      }
    }
    MhBone bone;
    bone.name = name;
    bone.head = stringOf(member(b, "head", source, where), source, where + ".head");
    bone.tail = stringOf(member(b, "tail", source, where), source, where + ".tail");
    requireJoint(bone.head, where + ".head");
    requireJoint(bone.tail, where + ".tail");
    bone.parent = optionalString(b, "parent", source, where);
    bone.rotationPlane = optionalString(b, "rotation_plane", source, where);
    if (!bone.rotationPlane.empty() && !s.planes.contains(bone.rotationPlane)) {
      throw Error(at(source, where) + ": rotation plane '" + messageText(bone.rotationPlane) +
                  "' is not in \"planes\"");
    }
    bone.reference = optionalString(b, "reference", source, where);
    s.bones.push_back(std::move(bone));
  }
  for (MhBone& bone : s.bones) {
    if (bone.parent.empty()) continue;
    bone.parentIndex = s.boneIndex(bone.parent);
    if (bone.parentIndex < 0) {
      throw Error(at(source, "bones." + bone.name) + ": parent '" + messageText(bone.parent) +
                  "' is not a bone");
    }
  }
  for (const MhBone& bone : s.bones) {
    int b = bone.parentIndex;
    for (std::size_t steps = 0; b >= 0; ++steps) {
      if (steps > s.bones.size() || b == s.boneIndex(bone.name)) {
        throw Error(at(source, "bones." + bone.name) + ": its parents form a cycle");
      }
      b = s.bones[b].parentIndex;
    }
  }
  return s;
}

MhSkeleton readMhSkeleton(const std::string& path, int vertexCount) {
  return parseMhSkeleton(readFileBytes(path, "a MakeHuman .mhskel skeleton"), path, vertexCount);
}

// ---------------------------------------------------------------------------------------------
// .mhw

MhWeights parseMhWeights(std::string_view text, const std::string& source, int vertexCount) {
  const Json j = parseStrictJson(text, source);
  requireObject(j, source, "the top level");
  MhWeights w;
  w.name = optionalString(j, "name", source, "the top level");
  const Json& bones = member(j, "weights", source, "the top level");
  requireObject(bones, source, "weights");
  for (const auto& [bone, pairs] : bones.items()) {
    const std::string where = "weights." + bone;
    requireArray(pairs, source, where);
    std::vector<std::pair<int, float>> list;
    list.reserve(pairs.size());
    for (const Json& p : pairs) {
      if (!p.is_array() || p.size() != 2 || !p[1].is_number()) {
        throw Error(at(source, where) + ": expected [vertex, weight] pairs, found " +
                    messageText(p.dump(), 40));
      }
      const int v = vertexOf(p[0], vertexCount, source, where);
      const double x = p[1].get<double>();
      if (!std::isfinite(x) || x < 0 || !std::isfinite(static_cast<float>(x))) {
        throw Error(at(source, where) + ": weight " + messageText(p[1].dump(), 32) + " of vertex " +
                    std::to_string(v) + " is not a finite number >= 0");
      }
      list.emplace_back(v, static_cast<float>(x));
    }
    std::vector<int> seen;
    for (const auto& [v, x] : list) seen.push_back(v);
    std::sort(seen.begin(), seen.end());
    if (const auto d = std::adjacent_find(seen.begin(), seen.end()); d != seen.end()) {
      throw Error(at(source, where) + ": vertex " + std::to_string(*d) + " is weighted twice");
    }
    w.bones.emplace(bone, std::move(list));
  }
  return w;
}

MhWeights readMhWeights(const std::string& path, int vertexCount) {
  return parseMhWeights(readFileBytes(path, "a MakeHuman .mhw weights file"), path, vertexCount);
}

MhInfluences denseInfluences(const MhWeights& weights, const std::vector<std::string>& boneNames,
                             int vertexCount, int maxInfluences) {
  if (maxInfluences < 1) throw Error("denseInfluences: maxInfluences must be >= 1");
  if (vertexCount < 0) throw Error("denseInfluences: vertexCount must be >= 0");
  std::vector<std::vector<std::pair<float, int>>> perVertex(static_cast<std::size_t>(vertexCount));
  for (const auto& [bone, list] : weights.bones) {
    const auto it = std::find(boneNames.begin(), boneNames.end(), bone);
    if (it == boneNames.end()) {
      throw Error("MakeHuman weights '" + messageText(weights.name) + "': bone '" +
                  messageText(bone) + "' is not in the skeleton");
    }
    const int b = static_cast<int>(it - boneNames.begin());
    for (const auto& [v, x] : list) {
      if (v < 0 || v >= vertexCount) {
        throw Error("MakeHuman weights: bone '" + messageText(bone) + "' weights vertex " +
                    std::to_string(v) + ", outside the mesh's " + std::to_string(vertexCount));
      }
      if (x > 0) perVertex[v].emplace_back(x, b);
    }
  }
  MhInfluences out;
  out.perVertex = maxInfluences;
  const std::size_t k = static_cast<std::size_t>(maxInfluences);
  out.bone.assign(perVertex.size() * k, -1);
  out.weight.assign(perVertex.size() * k, 0.0f);
  for (std::size_t v = 0; v < perVertex.size(); ++v) {
    auto& list = perVertex[v];
    std::sort(list.begin(), list.end(), [](const auto& a, const auto& b) {
      return a.first != b.first ? a.first > b.first : a.second < b.second;
    });
    const std::size_t n = std::min(k, list.size());
    double sum = 0;
    for (std::size_t i = 0; i < n; ++i) sum += list[i].first;
    for (std::size_t i = 0; i < n; ++i) {
      out.bone[v * k + i] = list[i].second;
      out.weight[v * k + i] = static_cast<float>(list[i].first / sum);
    }
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// modeling_modifiers.json

std::vector<std::string> MhModifiers::macroVariables() const {
  std::vector<std::string> out;
  for (const MhModifierGroup& g : groups) {
    for (const MhModifier& m : g.modifiers) {
      if (!m.macroVariable.empty()) out.push_back(m.macroVariable);
    }
  }
  return out;
}

std::vector<std::string> MhModifiers::targetPaths() const {
  std::vector<std::string> out;
  for (const MhModifierGroup& g : groups) {
    for (const MhModifier& m : g.modifiers) {
      if (m.target.empty()) continue;
      if (m.minWord.empty()) {
        out.push_back(g.name + "/" + m.target);
      } else {
        out.push_back(g.name + "/" + m.target + "-" + m.minWord);
        out.push_back(g.name + "/" + m.target + "-" + m.maxWord);
      }
    }
  }
  return out;
}

MhModifiers parseMhModifiers(std::string_view text, const std::string& source) {
  const Json j = parseStrictJson(text, source);
  requireArray(j, source, "the top level");
  MhModifiers out;
  for (std::size_t gi = 0; gi < j.size(); ++gi) {
    const Json& g = j[gi];
    const std::string gw = "group " + std::to_string(gi);
    requireObject(g, source, gw);
    for (const auto& [key, value] : g.items()) {
      if (key != "group" && key != "modifiers" && key != "sortOrder" && key != "label") {
        throw Error(at(source, gw) + ": unknown key '" + messageText(key) + "'");
      }
    }
    MhModifierGroup group;
    group.name = stringOf(member(g, "group", source, gw), source, gw + ".group");
    const std::string where = "group '" + group.name + "'";
    const Json& mods = member(g, "modifiers", source, where);
    requireArray(mods, source, where + ".modifiers");
    for (std::size_t mi = 0; mi < mods.size(); ++mi) {
      const Json& m = mods[mi];
      const std::string mw = where + " modifier " + std::to_string(mi);
      requireObject(m, source, mw);
      for (const auto& [key, value] : m.items()) {
        if (key != "target" && key != "min" && key != "max" && key != "mid" &&
            key != "macrovar" && key != "modifierType" && key != "label" && key != "cam") {
          throw Error(at(source, mw) + ": unknown key '" + messageText(key) + "'");
        }
      }
      MhModifier mod;
      mod.target = optionalString(m, "target", source, mw);
      mod.minWord = optionalString(m, "min", source, mw);
      mod.maxWord = optionalString(m, "max", source, mw);
      mod.macroVariable = optionalString(m, "macrovar", source, mw);
      mod.modifierType = optionalString(m, "modifierType", source, mw);
      if (mod.target.empty() == mod.macroVariable.empty()) {
        throw Error(at(source, mw) + ": needs exactly one of \"target\" and \"macrovar\"");
      }
      if (mod.minWord.empty() != mod.maxWord.empty()) {
        throw Error(at(source, mw) + ": \"min\" and \"max\" come together");
      }
      group.modifiers.push_back(std::move(mod));
    }
    out.groups.push_back(std::move(group));
  }
  return out;
}

MhModifiers readMhModifiers(const std::string& path) {
  return parseMhModifiers(readFileBytes(path, "modeling_modifiers.json"), path);
}

}  // namespace panoman
