#pragma once
// Reading a whole file for the parsers that take their input from memory (parseMesh, parseBvh,
// the MakeHuman readers, the template's .zae).

#include <string>
#include <string_view>

namespace panoman {

/// The bytes of the file at `path`. Throws panoman::Error with a one-line message that starts
/// with the path when the file does not exist ("file not found; check the path"), is not a
/// regular file ("is not a regular file; pass the path of <what>", e.g. what = "a .bvh motion
/// file"), cannot be opened or cannot be read.
std::string readFileBytes(const std::string& path, std::string_view what);

}  // namespace panoman
