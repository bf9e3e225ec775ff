// libFuzzer target: the model loader. An input starting with a zip signature is a model file
// (loadModel's path in memory: parseNpz, then modelFromArchive); any other input is fuzz_support.h's container of .npy records, parsed with
// parseNpy and checked with modelFromArchive, so mutations reach the model's own checks without
// having to keep the zip's CRCs right. A model that loads is blended once (modelRla), which must
// not fail: the loader's checks are what the evaluator relies on.
#include <cstdint>
#include <span>
#include <string_view>

#include "core/io/npz.h"
#include "core/model/model.h"
#include "tests/fuzz/fuzz_support.h"

namespace {

panoman::NpzArchive parseRecords(std::string_view text, const std::string& source) {
  using panoman::fuzz::kNpyRecord;
  panoman::NpzArchive archive;
  std::size_t at = text.find(kNpyRecord);
  while (at != std::string_view::npos) {
    const std::size_t nameStart = at + kNpyRecord.size();
    const std::size_t nameEnd = text.find('\n', nameStart);
    if (nameEnd == std::string_view::npos) break;
    const std::size_t next = text.find(kNpyRecord, nameEnd);
    const std::string name(text.substr(nameStart, nameEnd - nameStart));
    const std::string_view body =
        text.substr(nameEnd + 1, (next == std::string_view::npos ? text.size() : next) - nameEnd - 1);
    archive.insert_or_assign(
        name, panoman::parseNpy(std::span(reinterpret_cast<const std::uint8_t*>(body.data()),
                                          body.size()),
                                source));
    at = next;
  }
  return archive;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace panoman;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const bool zip = text.starts_with("PK");
  const std::string source = "fuzz-model.npz";
  fuzz::expectOnlyError(source, [&] {
    const PanoManModel model = modelFromArchive(
        zip ? parseNpz(std::span(data, size), source) : parseRecords(text, source), source);
    (void)modelRla(model, neutralParams(model));
  });
  return 0;
}
