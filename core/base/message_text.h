#pragma once
// Names and values from input files inside error messages, which are one line (core/base/error.h).

#include <cstddef>
#include <string>
#include <string_view>

namespace panoman {

/// `text` (a name or value from an input file) as it may appear inside a one-line message:
/// control characters — line breaks, tabs, NUL, DEL — become '?' (UTF-8 is kept), and text
/// longer than `limit` bytes is cut at a character boundary and ends in "...".
inline std::string messageText(std::string_view text, std::size_t limit = 64) {
  const bool cut = text.size() > limit;
  if (cut) {
    // Cut before the character that byte `limit` belongs to when it continues one.
    std::size_t end = limit;
    while (end > 0 && (static_cast<unsigned char>(text[end]) & 0xC0) == 0x80) --end;
    text = text.substr(0, end);
  }
  std::string out(text);
  for (char& c : out) {
    const auto u = static_cast<unsigned char>(c);
    if (u < 0x20 || u == 0x7F) c = '?';
  }
  if (cut) out += "...";
  return out;
}

}  // namespace panoman
