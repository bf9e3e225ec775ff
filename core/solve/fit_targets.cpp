// The fit targets file (core/solve/fit.h): {"constraints": [...]} of point and parameter targets,
// checked against the model. Apart from the solver so that what reads the file (the fuzz target,
// `panoman fit` before it loads anything heavy) does not pull the solver in.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "core/base/error.h"
#include "core/base/message_text.h"
#include "core/solve/fit.h"

namespace panoman {
namespace {

/// "body" -> kGroupBody etc.; -1 if unknown.
template <std::size_t N>
int nameIndex(const char* const (&names)[N], const std::string& s) {
  for (std::size_t i = 0; i < N; ++i)
    if (s == names[i]) return static_cast<int>(i);
  return -1;
}

bool parseIndex(const std::string& s, int& out) {
  if (s.empty() || s.size() > 9 || !std::all_of(s.begin(), s.end(), ::isdigit)) return false;
  out = std::stoi(s);
  return true;
}

}  // namespace

FitParam parseParam(const std::string& name, const PanoManModel& m, const std::string& where) {
  FitParam p;
  p.name = name;
  std::vector<std::string> parts;
  std::stringstream ss(name);
  for (std::string part; std::getline(ss, part, '.');) parts.push_back(part);
  if (parts.size() == 2 && parts[0] == "alpha") {
    p.alpha = true;
    if (!parseIndex(parts[1], p.index) || p.index >= kModelShapeComponents)
      throw Error(where + ": parameter '" + messageText(name) + "': alpha index must be 0-" +
                  std::to_string(kModelShapeComponents - 1));
    return p;
  }
  if (parts.size() == 4 && parts[0] == "beta") {
    p.group = nameIndex(kModelGroupNames, parts[1]);
    p.kind = nameIndex(kModelKindNames, parts[2]);
    if (p.group < 0 || p.kind < 0)
      throw Error(where + ": parameter '" + messageText(name) + "': expected beta.GROUP.KIND.INDEX with GROUP "
                  "body, face or hand and KIND rl or ra");
    const int K = m.numComponents(p.kind, p.group);
    if (!parseIndex(parts[3], p.index) || p.index >= K)
      throw Error(where + ": parameter '" + messageText(name) + "': index out of range [0, " +
                  std::to_string(K) + ")");
    return p;
  }
  throw Error(where + ": unknown parameter '" + messageText(name) + "' (expected alpha.I or beta.GROUP.KIND.I)");
}

namespace {

double finiteNumber(const nlohmann::json& v, const std::string& where, const std::string& key) {
  if (!v.is_number()) throw Error(where + ": '" + key + "' must be a number");
  const double x = v.get<double>();
  if (!std::isfinite(x)) throw Error(where + ": '" + key + "' is not finite");
  return x;
}

}  // namespace

FitTargets parseFitTargets(const nlohmann::json& doc, const PanoManModel& m, const std::string& what) {
  if (!doc.is_object() || !doc.contains("constraints"))
    throw Error(what + ": expected an object {\"constraints\": [...]}");
  const nlohmann::json& list = doc["constraints"];
  if (!list.is_array()) throw Error(what + ": 'constraints' must be an array");
  if (list.empty()) throw Error(what + ": the constraint list is empty");
  FitTargets t;
  for (std::size_t k = 0; k < list.size(); ++k) {
    const std::string where = what + ": constraints[" + std::to_string(k) + "]";
    const nlohmann::json& e = list[k];
    if (!e.is_object()) throw Error(where + ": expected an object");
    for (const auto& item : e.items()) {
      const std::string& key = item.key();
      if (key != "vertex" && key != "joint" && key != "position" && key != "weight" &&
          key != "param" && key != "value")
        throw Error(where + ": unknown key '" + messageText(key) + "'");
    }
    double weight = 1.0;
    if (e.contains("weight")) {
      weight = finiteNumber(e["weight"], where, "weight");
      if (weight < 0) throw Error(where + ": 'weight' must not be negative");
    }
    const int kinds = static_cast<int>(e.contains("vertex")) + static_cast<int>(e.contains("joint")) +
                      static_cast<int>(e.contains("param"));
    if (kinds != 1) throw Error(where + ": give exactly one of 'vertex', 'joint' or 'param'");
    if (e.contains("param")) {
      if (!e["param"].is_string()) throw Error(where + ": 'param' must be a string");
      if (e.contains("position")) throw Error(where + ": a parameter target has a 'value', not a 'position'");
      if (!e.contains("value")) throw Error(where + ": parameter target without 'value'");
      FitParam p = parseParam(e["param"].get<std::string>(), m, where);
      p.value = finiteNumber(e["value"], where, "value");
      p.weight = weight;
      t.params.push_back(std::move(p));
      continue;
    }
    if (e.contains("value")) throw Error(where + ": a point target has a 'position', not a 'value'");
    FitPoint p;
    p.weight = weight;
    if (e.contains("vertex")) {
      const nlohmann::json& v = e["vertex"];
      if (!v.is_number_integer()) throw Error(where + ": 'vertex' must be an integer");
      const std::int64_t i = v.get<std::int64_t>();
      if (i < 0 || i >= m.numVertices())
        throw Error(where + ": vertex " + std::to_string(i) + " out of range [0, " +
                    std::to_string(m.numVertices()) + ")");
      p.vertex = static_cast<int>(i);
      p.name = "vertex " + std::to_string(i);
    } else {
      if (!e["joint"].is_string()) throw Error(where + ": 'joint' must be a string");
      const std::string name = e["joint"].get<std::string>();
      const auto it = std::find(m.jointNames.begin(), m.jointNames.end(), name);
      if (it == m.jointNames.end()) throw Error(where + ": unknown joint '" + messageText(name) + "'");
      p.joint = static_cast<int>(it - m.jointNames.begin());
      p.name = name;
    }
    if (!e.contains("position")) throw Error(where + ": point target without 'position'");
    const nlohmann::json& pos = e["position"];
    if (!pos.is_array() || pos.size() != 3) throw Error(where + ": 'position' must be [x, y, z]");
    for (int c = 0; c < 3; ++c) p.position[c] = finiteNumber(pos[static_cast<std::size_t>(c)], where, "position");
    t.points.push_back(std::move(p));
  }
  return t;
}

FitTargets readFitTargets(const std::string& path, const PanoManModel& m) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path + ": cannot open the targets file");
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) throw Error(path + ": read error; check the disk and the file");
  return parseFitTargetsText(text, m, path);
}

FitTargets parseFitTargetsText(std::string_view text, const PanoManModel& m,
                               const std::string& path) {
  nlohmann::json doc;
  try {
    doc = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {  // syntax, or a number out of range (1e999)
    std::string msg = e.what();
    std::replace(msg.begin(), msg.end(), '\n', ' ');
    throw Error(path + ": malformed JSON (" + msg + ")");
  }
  return parseFitTargets(doc, m, path);
}

}  // namespace panoman
