#pragma once
// The replay snapshot: a ReplayState in one common/binary_io frame (magic "ESREPLAY", format kSnapshotVersion),
// written atomically (tmp file, fsync, rename), so a crash mid-write leaves the previous snapshot intact. The
// payload layout is in docs/protocol.md. Reading builds a whole new state or throws: a torn, corrupt or foreign
// file is never half-loaded.

#include <cstdint>
#include <string>

#include "replay/replay_state.h"

namespace es {

// Version 2 added the env digest, version 3 the run's end (finished_by); both older ones are still read (a
// digest unknown, 0; a run not finished).
constexpr uint32_t kSnapshotVersion = 3;

// Throws std::runtime_error naming the path when the file cannot be written.
void write_snapshot(const std::string& path, const ReplayState& state);
// A new state of this shape holding the snapshot at path, its env_digest the snapshot's. Throws
// std::runtime_error naming the path and the problem: missing, not a replay snapshot, another format version,
// truncated, checksum mismatch, another env or dimensions, another env digest (unless accept_env_change), more
// transitions than shape.capacity, or bytes left over.
ReplayState read_snapshot(const std::string& path, const ReplayShape& shape, bool accept_env_change = false);

}  // namespace es
