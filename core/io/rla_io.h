#pragma once
// The RLA file of `panoman rla` / `panoman reconstruct`: an .npz holding float64 `rl`, `ra`
// (length #E) and int32 `edges` (#E by 2, vertex indices, in Topology's edge order).

#include <string>

#include "core/geometry/rla.h"
#include "core/geometry/topology.h"

namespace panoman {

/// Writes x for the mesh `topo` to `path` atomically. Precondition: x.rl, x.ra have #E entries.
void writeRlaFile(const std::string& path, const Topology& topo, const Rla& x);

/// Reads an RLA file made for `topo`. Throws Error naming the file and the array when an array is
/// missing, has the wrong dtype or length, holds NaN / infinity, or when its edges are not those
/// of `topo` (the file was made for another mesh).
Rla readRlaFile(const std::string& path, const Topology& topo);

}  // namespace panoman
