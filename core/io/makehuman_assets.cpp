#include "core/io/file_bytes.h"
#include "core/io/makehuman_assets.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <span>

#include "core/io/atomic_file.h"
#include "core/io/bvh.h"
#include "core/base/error.h"
#include "core/io/mh_json.h"
#include "core/base/message_text.h"

namespace panoman {

namespace fs = std::filesystem;

namespace {

constexpr const char* kIndicesSuffix = "/indices";
constexpr const char* kOffsetsSuffix = "/offsets";

bool hasSuffix(const std::string& s, std::string_view suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

/// Validates a copied file by what it is; files of other kinds pass as they are.
void validateFile(const std::string& rel, const std::string& bytes, const std::string& source,
                  int vertexCount) {
  const std::string ext = fs::path(rel).extension().string();
  if (ext == ".obj") parseMhBaseMesh(bytes, source);
  else if (ext == ".mhskel") parseMhSkeleton(bytes, source, vertexCount);
  else if (ext == ".mhw") parseMhWeights(bytes, source, vertexCount);
  else if (fs::path(rel).filename() == "modeling_modifiers.json") parseMhModifiers(bytes, source);
  else if (ext == ".json") parseStrictJson(bytes, source);
  else if (ext == ".bvh") parseBvh(bytes, source);
}

}  // namespace

NpzArchive mhTargetsToNpz(const std::map<std::string, MhTarget>& targets) {
  NpzArchive a;
  for (const auto& [name, t] : targets) {
    const auto n = static_cast<std::int64_t>(t.indices.size());
    a[name + kIndicesSuffix] = NpyArray::fromInt32(t.indices, {n});
    a[name + kOffsetsSuffix] =
        NpyArray::fromFloats(std::span<const float>(t.offsets.data(), t.offsets.size()), {n, 3});
  }
  return a;
}

std::map<std::string, MhTarget> mhTargetsFromNpz(const NpzArchive& archive,
                                                 const std::string& source, int vertexCount) {
  std::map<std::string, MhTarget> out;
  for (const auto& [entry, array] : archive) {
    std::string name;
    if (hasSuffix(entry, kIndicesSuffix)) name = entry.substr(0, entry.size() - 8);
    else if (hasSuffix(entry, kOffsetsSuffix)) name = entry.substr(0, entry.size() - 8);
    else {
      throw Error(source + ": array '" + messageText(entry) +
                  "' is neither NAME/indices nor NAME/offsets");
    }
    if (name.empty()) throw Error(source + ": array '" + messageText(entry) + "' has no target name");
    if (out.contains(name)) continue;
    const NpyArray& ia = requireArray(archive, source, name + kIndicesSuffix, DType::Int32, {-1});
    const std::int64_t n = ia.shape[0];
    const NpyArray& oa = requireArray(archive, source, name + kOffsetsSuffix, DType::Float32, {n, 3});
    requireFinite(oa, source, name + kOffsetsSuffix);
    MhTarget t;
    t.indices = ia.asInt32();
    for (std::size_t i = 0; i < t.indices.size(); ++i) {
      const std::int32_t v = t.indices[i];
      if (v < 0 || (vertexCount >= 0 && v >= vertexCount) || (i > 0 && v <= t.indices[i - 1])) {
        throw Error(source + ": array '" + messageText(name) + kIndicesSuffix + "': element " +
                    std::to_string(i) + " = " + std::to_string(v) +
                    " is out of range or not above the previous one (indices must increase, in [0, " +
                    std::to_string(vertexCount) + "))");
      }
    }
    const std::vector<float> off = oa.asFloats();
    t.offsets = Eigen::Map<const MhOffsets>(off.data(), static_cast<Eigen::Index>(n), 3);
    out.emplace(name, std::move(t));
  }
  return out;
}

MhImportSummary importMakeHuman(const std::string& dataDir, const std::string& outDir,
                                const MhProgress& progress) {
  std::error_code ec;
  if (!fs::is_directory(dataDir, ec)) {
    throw Error(dataDir + ": not a folder; pass a MakeHuman data folder (3dobjs/, targets/, ...)");
  }
  if (fs::exists(outDir, ec) && fs::equivalent(dataDir, outDir, ec)) {
    throw Error(outDir + ": the output folder is the data folder; choose another --out");
  }
  const fs::path root(dataDir);
  const std::string basePath = (root / "3dobjs" / "base.obj").string();
  const MhBaseMesh base = readMhBaseMesh(basePath);
  MhImportSummary summary;
  summary.vertexCount = static_cast<int>(base.positions.rows());

  std::vector<std::string> targetFiles, otherFiles;
  for (auto it = fs::recursive_directory_iterator(root, ec); !ec && it != fs::end(it);
       it.increment(ec)) {
    const std::string rel = fs::relative(it->path(), root).generic_string();
    if (it->path().filename().string().starts_with(".")) {
      if (it->is_directory()) it.disable_recursion_pending();
      continue;
    }
    if (!it->is_regular_file()) continue;
    if (rel.starts_with("targets/") && hasSuffix(rel, ".target")) targetFiles.push_back(rel);
    else otherFiles.push_back(rel);
  }
  if (ec) throw Error(dataDir + ": cannot list the folder: " + ec.message());
  if (targetFiles.empty()) throw Error(dataDir + ": no targets/**/*.target files");
  std::sort(targetFiles.begin(), targetFiles.end());
  std::sort(otherFiles.begin(), otherFiles.end());

  std::map<std::string, MhTarget> targets;
  for (std::size_t i = 0; i < targetFiles.size(); ++i) {
    const std::string& rel = targetFiles[i];
    const std::string path = (root / rel).string();
    const std::string bytes = readFileBytes(path, "a MakeHuman data file");
    summary.targetTextBytes += static_cast<long long>(bytes.size());
    const std::string name = rel.substr(8, rel.size() - 8 - 7);  // no "targets/", ".target"
    targets.emplace(name, parseMhTarget(bytes, path, summary.vertexCount));
    if (progress) progress("targets", static_cast<int>(i + 1), static_cast<int>(targetFiles.size()));
  }
  std::vector<std::pair<std::string, std::string>> copies;
  for (std::size_t i = 0; i < otherFiles.size(); ++i) {
    const std::string& rel = otherFiles[i];
    const std::string path = (root / rel).string();
    std::string bytes = readFileBytes(path, "a MakeHuman data file");
    validateFile(rel, bytes, path, summary.vertexCount);
    summary.copiedBytes += static_cast<long long>(bytes.size());
    copies.emplace_back(rel, std::move(bytes));
    if (progress) progress("other files", static_cast<int>(i + 1), static_cast<int>(otherFiles.size()));
  }

  const fs::path out(outDir);
  fs::create_directories(out, ec);
  if (ec) throw Error(outDir + ": cannot create the output folder: " + ec.message());
  const std::string npzPath = (out / "targets.npz").string();
  writeNpz(npzPath, mhTargetsToNpz(targets), /*compress=*/true);
  summary.targetsNpzBytes = static_cast<long long>(fs::file_size(npzPath, ec));
  for (std::size_t i = 0; i < copies.size(); ++i) {
    const fs::path to = out / copies[i].first;
    fs::create_directories(to.parent_path(), ec);
    if (ec) throw Error(to.parent_path().string() + ": cannot create the folder: " + ec.message());
    writeFileAtomically(to.string(), copies[i].second);
    summary.copied.push_back(copies[i].first);
    if (progress) progress("writing", static_cast<int>(i + 1), static_cast<int>(copies.size()));
  }
  summary.targetCount = static_cast<int>(targets.size());
  return summary;
}

std::string MakeHumanAssets::path(const std::string& relative) const {
  return (fs::path(dir) / relative).string();
}

MakeHumanAssets loadMakeHumanAssets(const std::string& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) {
    throw Error(dir + ": no MakeHuman assets folder; run `panoman import-makehuman DATA --out " +
                dir + "`");
  }
  MakeHumanAssets a;
  a.dir = dir;
  a.base = readMhBaseMesh(a.path("3dobjs/base.obj"));
  const int nv = static_cast<int>(a.base.positions.rows());
  const std::string npz = a.path("targets.npz");
  a.targets = mhTargetsFromNpz(readNpz(npz), npz, nv);
  a.skeleton = readMhSkeleton(a.path("rigs/default.mhskel"), nv);
  const std::string weightsPath = a.path("rigs/default_weights.mhw");
  a.weights = readMhWeights(weightsPath, nv);
  for (const auto& [bone, list] : a.weights.bones) {
    if (a.skeleton.boneIndex(bone) < 0) {
      throw Error(weightsPath + ": bone '" + messageText(bone) +
                  "' is not in rigs/default.mhskel");
    }
  }
  a.modifiers = readMhModifiers(a.path("modifiers/modeling_modifiers.json"));
  return a;
}

}  // namespace panoman
