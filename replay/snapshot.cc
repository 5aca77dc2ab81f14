#include "replay/snapshot.h"

#include <sstream>

namespace es {
namespace {

constexpr const char* kMagic = "ESREPLAY";

// Appends to a string reserved for the whole payload. A std::ostringstream would regrow its buffer by doubling,
// holding up to twice the payload (gigabytes for a large buffer) while it copies.
class StringAppender : public std::streambuf {
 public:
  explicit StringAppender(std::string& out) : out_(out) {}

 protected:
  std::streamsize xsputn(const char* data, std::streamsize n) override {
    out_.append(data, static_cast<size_t>(n));
    return n;
  }
  int_type overflow(int_type c) override {
    if (!traits_type::eq_int_type(c, traits_type::eof())) out_.push_back(traits_type::to_char_type(c));
    return traits_type::not_eof(c);
  }

 private:
  std::string& out_;
};

// An upper bound on the payload size: the stored floats, plus generous room for the actor table and counters.
size_t payload_bound(const ReplayState& state) {
  const auto& b = state.buffer;
  const size_t floats_per_transition = 2 * static_cast<size_t>(b.obs_dim()) + static_cast<size_t>(b.act_dim()) + 3;
  return sizeof(float) * floats_per_transition * static_cast<size_t>(b.size()) + (size_t{1} << 20) +
         state.actors.size() * 2200;
}

}  // namespace

void write_snapshot(const std::string& path, const ReplayState& state) {
  std::string bytes;
  bytes.reserve(payload_bound(state));
  StringAppender appender(bytes);
  std::ostream payload(&appender);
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
  write_framed_file(path, kMagic, kSnapshotVersion, bytes);
}

ReplayState read_snapshot(const std::string& path, const ReplayShape& shape) {
  std::istringstream payload(read_framed_file(path, kMagic, kSnapshotVersion), std::ios::binary);
  BinaryReader r(payload, path);
  const std::string env_id = r.string("env id", 1024);
  if (env_id != shape.env_id)
    r.fail("replay snapshot of env '" + env_id + "', this replay serves '" + shape.env_id + "'");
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
