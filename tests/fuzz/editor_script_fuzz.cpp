// libFuzzer target: editor scripts (panoman::editor::parseEditorScript, the text in memory).
#include <string>

#include "app/editor/editor_script.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace panoman;
  const std::string text(reinterpret_cast<const char*>(data), size);
  const std::string source = "fuzz-script.json";
  fuzz::expectOnlyError(source, [&] {
    const editor::EditorScript s = editor::parseEditorScript(text, source);
    if (s.width_px <= 0 || s.height_px <= 0) __builtin_trap();
  });
  return 0;
}
