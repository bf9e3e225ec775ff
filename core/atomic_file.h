#pragma once
// Files are never half-written: everything the programs write goes to a temporary file in the
// target's folder, is flushed to disk and renamed over the target.

#include <string>
#include <string_view>

namespace panoman {

/// Writes `bytes` to `path` atomically: readers see the old file or the complete new one. On any
/// failure the temporary is removed, an existing file at `path` is left as it was, and Error names
/// `path` and the cause.
void writeFileAtomically(const std::string& path, std::string_view bytes);

}  // namespace panoman
