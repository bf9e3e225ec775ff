#include "app/editor/keyframes.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "core/base/error.h"

namespace panoman::editor {

namespace {

void checkTime(double time_s) {
  if (!std::isfinite(time_s) || time_s < 0)
    throw Error("keyframe time " + std::to_string(time_s) + " s: must be finite and >= 0");
}

void checkIndex(const std::vector<Keyframe>& keys, int index) {
  if (index < 0 || static_cast<std::size_t>(index) >= keys.size())
    throw Error("no keyframe " + std::to_string(index) + " (there are " +
                std::to_string(keys.size()) + ")");
}

EditorDoc lerp(const EditorDoc& a, const EditorDoc& b, double w) {
  EditorDoc d = a;
  d.params.alpha = (1 - w) * a.params.alpha + w * b.params.alpha;
  for (int k = 0; k < kModelKinds; ++k)
    for (int g = 0; g < kModelGroups; ++g) {
      if (a.params.beta[k][g].size() != b.params.beta[k][g].size())
        throw Error("keyframes of different models cannot be interpolated");
      d.params.beta[k][g] = (1 - w) * a.params.beta[k][g] + w * b.params.beta[k][g];
    }
  // Handles: shared vertices interpolate; the others belong to the nearer keyframe.
  const EditorDoc& nearer = w < 0.5 ? a : b;
  const EditorDoc& other = w < 0.5 ? b : a;
  d.handles.clear();
  for (const EditorHandle& h : nearer.handles) {
    EditorHandle out = h;
    for (const EditorHandle& o : other.handles)
      if (o.vertex == h.vertex) {
        const Eigen::Vector3d& ta = w < 0.5 ? h.target : o.target;
        const Eigen::Vector3d& tb = w < 0.5 ? o.target : h.target;
        out.target = (1 - w) * ta + w * tb;
      }
    d.handles.push_back(out);
  }
  // Joints: two poses by joints interpolate each joint's angles (absent: at rest) and the root's
  // offset; a pose by joints and one by beta cannot be blended, so the nearer decides.
  if (!a.jointsDeg.empty() && !b.jointsDeg.empty()) {
    d.jointsDeg.clear();
    const auto angles = [](const EditorDoc& doc, const std::string& name) {
      const auto it = doc.jointsDeg.find(name);
      return it == doc.jointsDeg.end() ? Eigen::Vector3d::Zero().eval() : it->second;
    };
    for (const EditorDoc* doc : {&a, &b})
      for (const auto& entry : doc->jointsDeg)
        d.jointsDeg[entry.first] = (1 - w) * angles(a, entry.first) + w * angles(b, entry.first);
    d.rootOffset_m = (1 - w) * a.rootOffset_m + w * b.rootOffset_m;
  } else {
    d.jointsDeg = nearer.jointsDeg;
    d.rootOffset_m = nearer.rootOffset_m;
  }
  return d;
}

}  // namespace

int insertKeyframe(std::vector<Keyframe>& keys, Keyframe key) {
  checkTime(key.time_s);
  for (std::size_t i = 0; i < keys.size(); ++i)
    if (std::abs(keys[i].time_s - key.time_s) < kKeyframeTimeEpsilon_s) {
      keys[i].doc = std::move(key.doc);
      return static_cast<int>(i);
    }
  const auto at = std::upper_bound(keys.begin(), keys.end(), key.time_s,
                                   [](double t, const Keyframe& k) { return t < k.time_s; });
  const auto index = at - keys.begin();  // before the insertion moves the storage
  keys.insert(at, std::move(key));
  return static_cast<int>(index);
}

int moveKeyframe(std::vector<Keyframe>& keys, int index, double time_s) {
  checkIndex(keys, index);
  checkTime(time_s);
  Keyframe k = keys[static_cast<std::size_t>(index)];
  keys.erase(keys.begin() + index);
  k.time_s = time_s;
  return insertKeyframe(keys, std::move(k));
}

void deleteKeyframe(std::vector<Keyframe>& keys, int index) {
  checkIndex(keys, index);
  keys.erase(keys.begin() + index);
}

EditorDoc interpolateKeyframes(const std::vector<Keyframe>& keys, double time_s) {
  if (keys.empty()) throw Error("no keyframes to interpolate");
  if (time_s <= keys.front().time_s) return keys.front().doc;
  if (time_s >= keys.back().time_s) return keys.back().doc;
  const auto b = std::upper_bound(keys.begin(), keys.end(), time_s,
                                  [](double t, const Keyframe& k) { return t < k.time_s; });
  const auto a = b - 1;
  const double w = (time_s - a->time_s) / (b->time_s - a->time_s);
  return lerp(a->doc, b->doc, w);
}

std::vector<EditorDoc> sampleKeyframes(const std::vector<Keyframe>& keys, double fps) {
  if (keys.empty()) throw Error("no keyframes to sample");
  if (!std::isfinite(fps) || fps <= 0) throw Error("keyframes: the fps must be positive");
  const double t0 = keys.front().time_s, span = keys.back().time_s - t0;
  const auto n = static_cast<long long>(std::floor(span * fps + 1e-9)) + 1;
  if (n > 100000) throw Error("keyframes: more than 100000 frames at this fps");
  std::vector<EditorDoc> docs;
  docs.reserve(static_cast<std::size_t>(n));
  for (long long k = 0; k < n; ++k)
    docs.push_back(interpolateKeyframes(keys, t0 + static_cast<double>(k) / fps));
  return docs;
}

}  // namespace panoman::editor
