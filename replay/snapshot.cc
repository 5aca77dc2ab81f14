#include "replay/snapshot.h"

#include <sstream>

namespace es {
namespace {

constexpr const char* kMagic = "ESREPLAY";

}  // namespace

void write_snapshot(const std::string& path, const ReplayState& state) {
  std::ostringstream payload(std::ios::binary);
  BinaryWriter w(payload);
  w.string(state.env_id);
  state.buffer.save(w);
  state.limiter.save(w);
  state.actors.save(w);
  state.refusals.save(w);
  w.pod<uint64_t>(state.sampled);
  w.pod<double>(state.insert_wait_s);
  w.pod<double>(state.sample_wait_s);
  if (!payload) throw std::runtime_error(path + ": cannot build the replay snapshot in memory");
  write_framed_file(path, kMagic, kSnapshotVersion, payload.view());
}

ReplayState read_snapshot(const std::string& path, const ReplayShape& shape) {
  std::istringstream payload(read_framed_file(path, kMagic, kSnapshotVersion), std::ios::binary);
  BinaryReader r(payload, path);
  const std::string env_id = r.string("env id", 1024);
  if (env_id != shape.env_id) r.fail("replay snapshot of env '" + env_id + "', this replay serves '" + shape.env_id + "'");
  ReplayState state(shape);
  state.buffer.load(r);
  state.limiter.load(r);
  state.actors.load(r);
  state.refusals.load(r);
  state.sampled = r.pod<uint64_t>("sampled");
  state.insert_wait_s = r.pod<double>("insert wait");
  state.sample_wait_s = r.pod<double>("sample wait");
  if (payload.peek() != std::char_traits<char>::eof()) r.fail("bytes left over after the replay snapshot");
  return state;
}

}  // namespace es
