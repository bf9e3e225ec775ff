#pragma once
// Internal to the MakeHuman readers (core/io/makehuman*.cpp): file bytes and strict JSON.

#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

namespace panoman {

/// `text` parsed as JSON, keeping key order; throws panoman::Error "<source>: ..." on invalid
/// JSON or an object with a key given twice (which nlohmann::json would silently collapse).
nlohmann::ordered_json parseStrictJson(std::string_view text, const std::string& source);

}  // namespace panoman
