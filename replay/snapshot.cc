#include "replay/snapshot.h"

namespace es {
namespace {

constexpr const char* kMagic = "ESREPLAY";

}  // namespace

void write_snapshot(const std::string& path, const ReplayState& state) {
  write_framed_file(path, kMagic, kSnapshotVersion, [&](BinaryWriter& w) {
    w.string(state.env_id);
    state.buffer.save(w);
    state.limiter.save(w);
    state.actors.save(w);
    state.refusals.save(w);
    w.pod<uint64_t>(state.sampled);
    w.pod<double>(state.insert_wait_s);
    w.pod<double>(state.sample_wait_s);
  });
}

ReplayState read_snapshot(const std::string& path, const ReplayShape& shape) {
  ReplayState state(shape);
  read_framed_file(path, kMagic, kSnapshotVersion, kSnapshotVersion, [&](BinaryReader& r, uint32_t) {
    const std::string env_id = r.string("env id", 1024);
    if (env_id != shape.env_id)
      r.fail("replay snapshot of env '" + env_id + "', this replay serves '" + shape.env_id + "'");
    state.buffer.load(r);
    state.limiter.load(r);
    state.actors.load(r);
    state.refusals.load(r);
    state.sampled = r.pod<uint64_t>("sampled");
    state.insert_wait_s = r.pod<double>("insert wait");
    state.sample_wait_s = r.pod<double>("sample wait");
  });
  return state;
}

}  // namespace es
