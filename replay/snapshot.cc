#include "replay/snapshot.h"

#include "common/env_digest.h"

namespace es {
namespace {

constexpr const char* kMagic = "ESREPLAY";

}  // namespace

void write_snapshot(const std::string& path, const ReplayState& state) {
  write_framed_file(path, kMagic, kSnapshotVersion, [&](BinaryWriter& w) {
    w.string(state.env_id);
    w.pod<uint32_t>(state.env_digest);
    state.buffer.save(w);
    state.limiter.save(w);
    state.actors.save(w);
    state.refusals.save(w);
    w.pod<uint64_t>(state.sampled);
    w.pod<double>(state.insert_wait_s);
    w.pod<double>(state.sample_wait_s);
    w.pod<uint8_t>(state.finished_by.has_value());
    w.pod<uint64_t>(state.finished_by.value_or(0));
  });
}

ReplayState read_snapshot(const std::string& path, const ReplayShape& shape, bool accept_env_change) {
  ReplayState state(shape);
  read_framed_file(path, kMagic, 1, kSnapshotVersion, [&](BinaryReader& r, uint32_t version) {
    const std::string env_id = r.string("env id", 1024);
    if (env_id != shape.env_id)
      r.fail("replay snapshot of env '" + env_id + "', this replay serves '" + shape.env_id + "'");
    state.env_digest = version >= 2 ? r.pod<uint32_t>("env digest") : 0;
    if (digests_differ(state.env_digest, shape.env_digest) && !accept_env_change)
      r.fail(env_change("the replay snapshot", state.env_digest, shape.env_digest) +
             ": its transitions are another env's; resume with --accept-env-change to go on anyway");
    state.buffer.load(r);
    state.limiter.load(r);
    state.actors.load(r);
    state.refusals.load(r);
    state.sampled = r.pod<uint64_t>("sampled");
    state.insert_wait_s = r.pod<double>("insert wait");
    state.sample_wait_s = r.pod<double>("sample wait");
    if (version >= 3) {
      const bool finished = r.pod<uint8_t>("run finished") != 0;
      const auto by = r.pod<uint64_t>("finished by");
      if (finished) state.finished_by = by;
    }
  });
  return state;
}

}  // namespace es
