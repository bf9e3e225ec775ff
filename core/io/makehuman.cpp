#include "core/io/makehuman.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <numeric>
#include <set>
#include <system_error>

#include "core/base/error.h"
#include "core/io/file_bytes.h"
#include "core/io/mh_json.h"
#include "core/base/message_text.h"
#include "core/base/text.h"

namespace panoman {


namespace {

// Built by append: g++ 12 -O2 warns a false -Wrestrict on "'" + std::string&& (GCC PR 105329).
std::string quoted(std::string_view token) {
  std::string out = "'";
  out += messageText(token, 32);
  out += '\'';
  return out;
}

/// Splits `text` into lines (LF or CRLF), calling f(lineNumber, line without comment).
template <class F>
void forEachLine(std::string_view text, F&& f) {
  long long lineNo = 0;
  std::size_t pos = 0;
  while (pos < text.size()) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(pos, end - pos);
    pos = end + 1;
    ++lineNo;
    if (const std::size_t hash = line.find('#'); hash != std::string_view::npos) {
      line = line.substr(0, hash);
    }
    f(lineNo, line);
  }
}

bool parseDouble(std::string_view tok, double& v) {
  if (tok.size() > 1 && tok[0] == '+' && tok[1] != '-') tok.remove_prefix(1);
  const auto [end, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), v);
  return ec == std::errc() && end == tok.data() + tok.size() && std::isfinite(v);
}

bool parseInt(std::string_view tok, long long& v) {
  const auto [end, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), v);
  return ec == std::errc() && end == tok.data() + tok.size();
}

[[noreturn]] void failAt(const std::string& source, long long line, const std::string& problem) {
  throw Error(source + ":" + std::to_string(line) + ": " + problem);
}

double readNumber(std::string_view tok, const std::string& source, long long line,
                  const char* what) {
  double v = 0;
  if (!parseDouble(tok, v)) {
    failAt(source, line, std::string(what) + " " + quoted(tok) + " is not a finite number");
  }
  return v;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// .target

MhTarget parseMhTarget(std::string_view text, const std::string& source, int vertexCount) {
  struct Row {
    std::int32_t index;
    float d[3];
    long long line;
  };
  std::vector<Row> rows;
  forEachLine(text, [&](long long lineNo, std::string_view line) {
    const std::vector<std::string_view> tok = tokens(line);
    if (tok.empty()) return;
    if (tok.size() != 4) {
      failAt(source, lineNo,
             "expected 'index dx dy dz', found " + std::to_string(tok.size()) + " fields");
    }
    long long index = 0;
    if (!parseInt(tok[0], index)) {
      failAt(source, lineNo, "vertex index " + quoted(tok[0]) + " is not an integer");
    }
    if (index < 0) failAt(source, lineNo, "vertex index " + std::to_string(index) + " is negative");
    if ((vertexCount >= 0 && index >= vertexCount) || index > INT32_MAX) {
      failAt(source, lineNo,
             "vertex index " + std::to_string(index) + " is out of range (the mesh has " +
                 std::to_string(vertexCount) + " vertices)");
    }
    Row r{static_cast<std::int32_t>(index), {}, lineNo};
    for (int k = 0; k < 3; ++k) {
      const double v = readNumber(tok[1 + k], source, lineNo, "offset");
      r.d[k] = static_cast<float>(v);
      if (!std::isfinite(r.d[k])) failAt(source, lineNo, "offset " + quoted(tok[1 + k]) + " overflows");
    }
    rows.push_back(r);
  });
  std::stable_sort(rows.begin(), rows.end(),
                   [](const Row& a, const Row& b) { return a.index < b.index; });
  MhTarget t;
  t.indices.resize(rows.size());
  t.offsets.resize(static_cast<Eigen::Index>(rows.size()), 3);
  for (std::size_t i = 0; i < rows.size(); ++i) {
    if (i > 0 && rows[i].index == rows[i - 1].index) {
      failAt(source, std::max(rows[i].line, rows[i - 1].line),
             "vertex index " + std::to_string(rows[i].index) + " given twice (also line " +
                 std::to_string(std::min(rows[i].line, rows[i - 1].line)) + ")");
    }
    t.indices[i] = rows[i].index;
    for (int k = 0; k < 3; ++k) t.offsets(static_cast<Eigen::Index>(i), k) = rows[i].d[k];
  }
  return t;
}

MhTarget readMhTarget(const std::string& path, int vertexCount) {
  return parseMhTarget(readFileBytes(path, "a MakeHuman .target file"), path, vertexCount);
}

// ---------------------------------------------------------------------------------------------
// base.obj

int MhBaseMesh::groupIndex(std::string_view name) const {
  for (std::size_t g = 0; g < groups.size(); ++g) {
    if (groups[g].name == name) return static_cast<int>(g);
  }
  return -1;
}

MhBaseMesh parseMhBaseMesh(std::string_view text, const std::string& source) {
  std::vector<double> v, vt;
  struct Corner {
    long long v, vt;
  };
  std::vector<Corner> corners;
  std::vector<long long> cornerLine;
  MhBaseMesh m;
  m.faceStart.push_back(0);
  std::map<std::string, int, std::less<>> groupByName;
  int currentGroup = -1;
  forEachLine(text, [&](long long lineNo, std::string_view line) {
    const std::vector<std::string_view> tok = tokens(line);
    if (tok.empty()) return;
    const std::string_view key = tok[0];
    if (key == "v" || key == "vt") {
      const std::size_t want = key == "v" ? 3 : 2;
      // "v x y z [w]" and "vt u v [w]": an optional last component is ignored.
      if (tok.size() != want + 1 && tok.size() != want + 2) {
        failAt(source, lineNo, std::string(key) + " needs " + std::to_string(want) + " numbers");
      }
      std::vector<double>& out = key == "v" ? v : vt;
      for (std::size_t k = 1; k < tok.size(); ++k) {
        const double x = readNumber(tok[k], source, lineNo, "coordinate");
        if (k <= want) out.push_back(x);
      }
    } else if (key == "f") {
      const std::size_t n = tok.size() - 1;
      if (n != 3 && n != 4) {
        failAt(source, lineNo, "a face needs 3 or 4 corners, found " + std::to_string(n));
      }
      int withUv = -1;
      const std::size_t first = corners.size();
      for (std::size_t k = 1; k < tok.size(); ++k) {
        const std::string_view c = tok[k];
        const std::size_t slash = c.find('/');
        const std::string_view vs = c.substr(0, slash);
        std::string_view ts;
        if (slash != std::string_view::npos) {
          ts = c.substr(slash + 1);
          ts = ts.substr(0, ts.find('/'));
        }
        long long vi = 0, ti = 0;
        if (!parseInt(vs, vi) || vi <= 0) {
          failAt(source, lineNo, "face corner " + quoted(c) + ": vertex index must be a positive integer");
        }
        if (!ts.empty() && (!parseInt(ts, ti) || ti <= 0)) {
          failAt(source, lineNo, "face corner " + quoted(c) + ": UV index must be a positive integer");
        }
        const int has = ts.empty() ? 0 : 1;
        if (withUv >= 0 && has != withUv) {
          failAt(source, lineNo, "face mixes corners with and without UV indices");
        }
        withUv = has;
        if (vi > static_cast<long long>(v.size() / 3)) {
          failAt(source, lineNo, "vertex index " + std::to_string(vi) + " is out of range (" +
                                     std::to_string(v.size() / 3) + " vertices so far)");
        }
        if (has && ti > static_cast<long long>(vt.size() / 2)) {
          failAt(source, lineNo, "UV index " + std::to_string(ti) + " is out of range (" +
                                     std::to_string(vt.size() / 2) + " UVs so far)");
        }
        for (std::size_t j = first; j < corners.size(); ++j) {
          if (corners[j].v == vi - 1) {
            failAt(source, lineNo, "face repeats vertex " + std::to_string(vi));
          }
        }
        corners.push_back({vi - 1, has ? ti - 1 : -1});
      }
      m.faceStart.push_back(static_cast<int>(corners.size()));
      m.faceGroup.push_back(currentGroup);
    } else if (key == "g") {
      std::string_view name = line.substr(line.find('g') + 1);
      const auto rest = tokens(name);
      if (rest.empty()) failAt(source, lineNo, "g needs a group name");
      const std::string groupName(rest.front().data(),
                                  rest.back().data() + rest.back().size() - rest.front().data());
      auto [it, added] = groupByName.try_emplace(groupName, static_cast<int>(m.groups.size()));
      if (added) m.groups.push_back(MhGroup{groupName, {}, {}});
      currentGroup = it->second;
    } else if (key == "s" || key == "o" || key == "usemtl" || key == "mtllib" || key == "vn") {
      // not needed: smoothing, object names, materials, normals
    } else {
      failAt(source, lineNo, "unknown statement " + quoted(key));
    }
  });
  if (v.empty()) throw Error(source + ": no vertices ('v' lines); is this an OBJ file?");
  const auto nv = static_cast<Eigen::Index>(v.size() / 3);
  m.positions = Eigen::Map<const Points>(v.data(), nv, 3);
  m.uvs.resize(static_cast<Eigen::Index>(vt.size() / 2), 2);
  for (Eigen::Index i = 0; i < m.uvs.rows(); ++i) m.uvs.row(i) << vt[2 * i], vt[2 * i + 1];
  m.cornerVertex.reserve(corners.size());
  m.cornerUv.reserve(corners.size());
  for (const Corner& c : corners) {
    m.cornerVertex.push_back(static_cast<int>(c.v));
    m.cornerUv.push_back(static_cast<int>(c.vt));
  }
  for (int f = 0; f < m.faceCount(); ++f) {
    if (m.faceGroup[f] < 0) continue;
    MhGroup& g = m.groups[m.faceGroup[f]];
    g.faces.push_back(f);
    for (int c = m.faceStart[f]; c < m.faceStart[f + 1]; ++c) g.vertices.push_back(m.cornerVertex[c]);
  }
  for (MhGroup& g : m.groups) {
    std::sort(g.vertices.begin(), g.vertices.end());
    g.vertices.erase(std::unique(g.vertices.begin(), g.vertices.end()), g.vertices.end());
  }
  return m;
}

MhBaseMesh readMhBaseMesh(const std::string& path) {
  return parseMhBaseMesh(readFileBytes(path, "MakeHuman's base.obj"), path);
}

// ---------------------------------------------------------------------------------------------
// .mhclo

namespace {

int readIndex(std::string_view tok, const std::string& source, long long line, int vertexCount) {
  long long i = 0;
  if (!parseInt(tok, i)) failAt(source, line, "vertex index " + quoted(tok) + " is not an integer");
  if (i < 0) failAt(source, line, "vertex index " + std::to_string(i) + " is negative");
  if ((vertexCount >= 0 && i >= vertexCount) || i > INT32_MAX) {
    failAt(source, line, "vertex index " + std::to_string(i) + " is out of range (the base mesh has " +
                             std::to_string(vertexCount) + " vertices)");
  }
  return static_cast<int>(i);
}

}  // namespace

MhClothes parseMhClothes(std::string_view text, const std::string& source, int vertexCount) {
  MhClothes c;
  enum class Section { Header, Verts, Delete } section = Section::Header;
  bool sawVerts = false;
  std::set<std::string, std::less<>> keys;
  forEachLine(text, [&](long long lineNo, std::string_view line) {
    const std::vector<std::string_view> tok = tokens(line);
    if (tok.empty()) return;
    long long probe = 0;
    // A line of numbers (a vertex, deleted vertices), not a "key value" line.
    const char c0 = tok[0][0];
    const bool numeric = (c0 >= '0' && c0 <= '9') || c0 == '-' || c0 == '+' || c0 == '.';
    if (section == Section::Verts && numeric) {
      if (tok.size() != 1 && tok.size() != 9) {
        failAt(source, lineNo, "a vertex line needs 1 or 9 fields ('i' or 'i j k wi wj wk dx dy dz'), found " +
                                   std::to_string(tok.size()));
      }
      MhClothesVertex v;
      if (tok.size() == 1) {
        const int i = readIndex(tok[0], source, lineNo, vertexCount);
        v.ref = {i, i, i};
        v.weight = {1.0, 0.0, 0.0};
      } else {
        for (int k = 0; k < 3; ++k) {
          v.ref[static_cast<std::size_t>(k)] = readIndex(tok[static_cast<std::size_t>(k)], source, lineNo, vertexCount);
          v.weight[static_cast<std::size_t>(k)] = readNumber(tok[static_cast<std::size_t>(3 + k)], source, lineNo, "weight");
          v.offset[k] = readNumber(tok[static_cast<std::size_t>(6 + k)], source, lineNo, "offset");
        }
      }
      c.vertices.push_back(v);
      return;
    }
    if (section == Section::Delete && numeric) {
      for (std::size_t k = 0; k < tok.size(); ++k) {
        if (tok[k] == "-") {
          if (k == 0 || k + 1 >= tok.size() || tok[k - 1] == "-") {
            failAt(source, lineNo, "a range needs the form 'a - b'");
          }
          const int a = c.deleteVertices.back();
          const int b = readIndex(tok[k + 1], source, lineNo, vertexCount);
          if (b < a) failAt(source, lineNo, "range " + std::to_string(a) + " - " + std::to_string(b) + " is empty");
          // A range expands to its vertices: bounded by the mesh, or without one by a count no
          // base mesh comes near, so a file cannot ask for gigabytes.
          const std::size_t limit = vertexCount >= 0 ? static_cast<std::size_t>(vertexCount)
                                                     : std::size_t{1} << 22;
          if (c.deleteVertices.size() + static_cast<std::size_t>(b - a) > limit)
            failAt(source, lineNo, "delete_verts names more than " + std::to_string(limit) +
                                       " vertices");
          for (int i = a + 1; i <= b; ++i) c.deleteVertices.push_back(i);
          ++k;
        } else {
          c.deleteVertices.push_back(readIndex(tok[k], source, lineNo, vertexCount));
        }
      }
      return;
    }
    const std::string key(tok[0]);
    if (numeric) failAt(source, lineNo, "number " + quoted(tok[0]) + " outside a 'verts' or 'delete_verts' section");
    if (!keys.insert(key).second) failAt(source, lineNo, "key " + quoted(tok[0]) + " given twice");
    const std::string_view rest =
        tok.size() > 1 ? line.substr(static_cast<std::size_t>(tok[1].data() - line.data()),
                                     static_cast<std::size_t>(tok.back().data() + tok.back().size() - tok[1].data()))
                       : std::string_view();
    section = Section::Header;
    if (key == "verts") {
      if (tok.size() != 2 || !parseInt(tok[1], probe)) failAt(source, lineNo, "expected 'verts N'");
      section = Section::Verts;
      sawVerts = true;
    } else if (key == "delete_verts") {
      section = Section::Delete;
    } else if (key == "x_scale" || key == "y_scale" || key == "z_scale") {
      if (tok.size() != 4) failAt(source, lineNo, "expected '" + key + " A B SIZE'");
      MhClothesScale& sc = c.scale[static_cast<std::size_t>(key[0] - 'x')];
      sc.a = readIndex(tok[1], source, lineNo, vertexCount);
      sc.b = readIndex(tok[2], source, lineNo, vertexCount);
      sc.size = readNumber(tok[3], source, lineNo, "scale");
      if (!(sc.size > 0)) failAt(source, lineNo, key + " size must be > 0");
    } else {
      if (key == "name") c.name = rest;
      else if (key == "uuid") c.uuid = rest;
      else if (key == "obj_file") c.objFile = rest;
      else if (key == "material") c.material = rest;
      else c.other.emplace_back(key, std::string(rest));
    }
  });
  if (!sawVerts) throw Error(source + ": no 'verts' section; is this a MakeHuman .mhclo file?");
  if (c.vertices.empty()) throw Error(source + ": the 'verts' section lists no vertices");
  if (c.objFile.empty()) throw Error(source + ": no 'obj_file' line naming the mesh it fits");
  return c;
}

MhClothes readMhClothes(const std::string& path, int vertexCount) {
  return parseMhClothes(readFileBytes(path, "a MakeHuman .mhclo file"), path, vertexCount);
}

Points fitMhClothes(const MhClothes& clothes, const Points& base, const std::string& source) {
  const auto inside = [&](int i) { return i >= 0 && i < base.rows(); };
  Eigen::Vector3d s = Eigen::Vector3d::Ones();
  for (int k = 0; k < 3; ++k) {
    const MhClothesScale& sc = clothes.scale[static_cast<std::size_t>(k)];
    if (sc.a < 0) continue;
    if (!inside(sc.a) || !inside(sc.b)) {
      throw Error(source + ": scale vertex outside the " + std::to_string(base.rows()) +
                  " vertices of the base mesh");
    }
    s[k] = std::abs(base(sc.a, k) - base(sc.b, k)) / sc.size;
    if (!(s[k] > 0)) throw Error(source + ": degenerate scale: its two vertices coincide");
  }
  Points P(static_cast<Eigen::Index>(clothes.vertices.size()), 3);
  for (std::size_t i = 0; i < clothes.vertices.size(); ++i) {
    const MhClothesVertex& v = clothes.vertices[i];
    Eigen::Vector3d p = s.cwiseProduct(v.offset);
    for (std::size_t k = 0; k < 3; ++k) {
      if (!inside(v.ref[k])) {
        throw Error(source + ": vertex " + std::to_string(i) + " refers to base vertex " +
                    std::to_string(v.ref[k]) + ", outside the " + std::to_string(base.rows()));
      }
      p += v.weight[k] * base.row(v.ref[k]).transpose();
    }
    P.row(static_cast<Eigen::Index>(i)) = p.transpose();
  }
  return P;
}

// ---------------------------------------------------------------------------------------------
// BVH, units

BvhMotion mhBvhToYUpMetres(const BvhMotion& motion) {
  BvhMotion out = motion;
  const auto convert = [](const Eigen::Vector3d& p) {
    return Eigen::Vector3d(0.1 * p.x(), 0.1 * p.z(), -0.1 * p.y());
  };
  for (BvhJoint& j : out.joints) {
    j.offset = convert(j.offset);
    j.endSite = convert(j.endSite);
    for (std::size_t c = 0; c < j.channels.size(); ++c) {
      const int col = j.firstChannel + static_cast<int>(c);
      BvhChannel& ch = j.channels[c];
      switch (ch) {
        case BvhChannel::Xposition: out.frames.col(col) *= 0.1; break;
        case BvhChannel::Yposition:
          ch = BvhChannel::Zposition;
          out.frames.col(col) *= -0.1;
          break;
        case BvhChannel::Zposition:
          ch = BvhChannel::Yposition;
          out.frames.col(col) *= 0.1;
          break;
        case BvhChannel::Xrotation: break;
        case BvhChannel::Yrotation:
          ch = BvhChannel::Zrotation;
          out.frames.col(col) *= -1.0;
          break;
        case BvhChannel::Zrotation: ch = BvhChannel::Yrotation; break;
      }
    }
  }
  return out;
}

Points mhToTemplateMetres(const Points& V) {
  Points out = 0.1 * V;
  out.col(1).array() += kMhTemplateOffsetY_m;
  return out;
}

// ---------------------------------------------------------------------------------------------
// Macro model

namespace {

constexpr double kAgeBreaks[4] = {0.0, 0.1875, 0.5, 1.0};
constexpr double kAgeYears[4] = {1.0, 10.0, 25.0, 90.0};

/// Hat-function weights of x over increasing breakpoints b[0..n-1] (x in [b0, b(n-1)]).
std::vector<double> hatWeights(double x, const double* b, int n) {
  std::vector<double> w(static_cast<std::size_t>(n), 0.0);
  for (int i = 0; i + 1 < n; ++i) {
    if (x >= b[i] && x <= b[i + 1]) {
      const double t = (x - b[i]) / (b[i + 1] - b[i]);
      w[i] = 1 - t;
      w[i + 1] = t;
      break;
    }
  }
  return w;
}

void requireUnit(double x, const char* name) {
  if (!std::isfinite(x) || x < 0 || x > 1) {
    throw Error(std::string("MakeHuman macro parameter ") + name + " = " + std::to_string(x) +
                " is outside [0, 1]");
  }
}

}  // namespace

double mhAgeYears(double age) {
  requireUnit(age, "age");
  const std::vector<double> w = hatWeights(age, kAgeBreaks, 4);
  double years = 0;
  for (int i = 0; i < 4; ++i) years += w[i] * kAgeYears[i];
  return years;
}

double mhAgeFromYears(double years) {
  if (!std::isfinite(years) || years < 1 || years > 90) {
    throw Error("MakeHuman age " + std::to_string(years) + " years is outside [1, 90]");
  }
  const std::vector<double> w = hatWeights(years, kAgeYears, 4);
  double age = 0;
  for (int i = 0; i < 4; ++i) age += w[i] * kAgeBreaks[i];
  return age;
}

std::map<std::string, double> mhMacroTargetWeights(const MhMacroParameters& p) {
  requireUnit(p.gender, "gender");
  requireUnit(p.age, "age");
  requireUnit(p.muscle, "muscle");
  requireUnit(p.weight, "weight");
  requireUnit(p.african, "african");
  requireUnit(p.asian, "asian");
  requireUnit(p.caucasian, "caucasian");
  requireUnit(p.height, "height");
  const double ethnicSum = p.african + p.asian + p.caucasian;
  if (ethnicSum <= 0) throw Error("MakeHuman ethnic shares sum to 0; give at least one > 0");
  const double levels[3] = {0.0, 0.5, 1.0};
  const std::vector<double> gw{1 - p.gender, p.gender};
  const std::vector<double> aw = hatWeights(p.age, kAgeBreaks, 4);
  const std::vector<double> mw = hatWeights(p.muscle, levels, 3);
  const std::vector<double> ww = hatWeights(p.weight, levels, 3);
  const char* genders[2] = {"female", "male"};
  const char* ages[4] = {"baby", "child", "young", "old"};
  const char* amounts[3] = {"min", "average", "max"};
  const std::pair<const char*, double> ethnic[3] = {
      {"african", p.african / ethnicSum}, {"asian", p.asian / ethnicSum},
      {"caucasian", p.caucasian / ethnicSum}};
  const std::pair<const char*, double> heights[2] = {{"min", std::max(0.0, 1 - 2 * p.height)},
                                                     {"max", std::max(0.0, 2 * p.height - 1)}};
  std::map<std::string, double> out;
  const std::string dir = "macrodetails/";
  for (int g = 0; g < 2; ++g) {
    for (int a = 0; a < 4; ++a) {
      const double ga = gw[g] * aw[a];
      if (ga == 0) continue;
      for (const auto& [eth, share] : ethnic) {
        if (share > 0) out[dir + eth + "-" + genders[g] + "-" + ages[a]] = share * ga;
      }
      for (int m = 0; m < 3; ++m) {
        for (int w = 0; w < 3; ++w) {
          const double weight = ga * mw[m] * ww[w];
          if (weight == 0) continue;
          const std::string gamw = std::string(genders[g]) + "-" + ages[a] + "-" + amounts[m] +
                                   "muscle-" + amounts[w] + "weight";
          out[dir + "universal-" + gamw] = weight;
          for (const auto& [level, h] : heights) {
            if (h > 0) out[dir + "height/" + gamw + "-" + level + "height"] = weight * h;
          }
        }
      }
    }
  }
  return out;
}

Points applyMhTargets(const Points& base, const std::map<std::string, MhTarget>& targets,
                      const std::map<std::string, double>& weights) {
  Points out = base;
  for (const auto& [name, w] : weights) {
    const auto it = targets.find(name);
    if (it == targets.end()) {
      throw Error("MakeHuman target '" + messageText(name) + "' is not among the " +
                  std::to_string(targets.size()) + " targets loaded");
    }
    const MhTarget& t = it->second;
    for (std::size_t i = 0; i < t.indices.size(); ++i) {
      const std::int32_t v = t.indices[i];
      if (v < 0 || v >= base.rows()) {
        throw Error("MakeHuman target '" + messageText(name) + "' moves vertex " +
                    std::to_string(v) + ", outside the mesh's " + std::to_string(base.rows()));
      }
      out.row(v) += w * t.offsets.row(static_cast<Eigen::Index>(i)).cast<double>();
    }
  }
  return out;
}

}  // namespace panoman
