#include "replay/journal.h"

#include <fcntl.h>
#include <sys/uio.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <stdexcept>

#include "common/binary_io.h"
#include "proto/wire.h"

namespace es {
namespace {

constexpr char kMagic[8] = {'E', 'S', 'J', 'O', 'U', 'R', 'N', 'L'};
// Version 2 took CRC-32C for zlib's CRC-32 (version 1), 4x faster here where the CPU has the instruction.
constexpr uint32_t kVersion = 2;
// A record is one stored batch: at most a message's floats, and its few other fields.
constexpr uint32_t kMaxRecordBytes = static_cast<uint32_t>(wire::kMaxMessageBytes) + (1u << 20);

std::string segment_path(const std::string& prefix, uint64_t n) {
  char suffix[24];
  std::snprintf(suffix, sizeof suffix, ".%06llu", static_cast<unsigned long long>(n));
  return prefix + suffix;
}

template <typename T>
void put(std::string& out, const T& value) {
  out.append(reinterpret_cast<const char*>(&value), sizeof(T));
}
void put_string(std::string& out, const std::string& s) {
  put<uint32_t>(out, static_cast<uint32_t>(s.size()));
  out.append(s);
}

// Reads a record's payload, each read checked against what is left.
class Cursor {
 public:
  explicit Cursor(const std::string& bytes) : at_(bytes.data()), end_(bytes.data() + bytes.size()) {}
  template <typename T>
  T get() {
    T value;
    take(&value, sizeof(T));
    return value;
  }
  std::string string() {
    const auto n = get<uint32_t>();
    need(n);
    std::string s(at_, n);
    at_ += n;
    return s;
  }
  void take(void* out, size_t n) {
    need(n);
    std::memcpy(out, at_, n);
    at_ += n;
  }
  bool done() const { return at_ == end_; }

 private:
  void need(size_t n) const {
    if (static_cast<size_t>(end_ - at_) < n) throw std::runtime_error("a record shorter than its fields");
  }
  const char* at_;
  const char* end_;
};

void decode_record(const std::string& payload, const JournalHeader& h, JournalRecord* r) {
  Cursor c(payload);
  r->routing_id = c.string();
  r->peer_id = c.string();
  r->incarnation = c.get<uint64_t>();
  r->inserted_before = c.get<int64_t>();
  r->meta.Clear();
  r->meta.set_sequence(c.get<uint64_t>());
  const auto count = c.get<uint32_t>();
  r->meta.set_count(count);
  r->meta.set_env_steps(c.get<uint64_t>());
  r->meta.set_policy_version(c.get<uint64_t>());
  r->meta.set_ack_wait_s(c.get<double>());
  const auto episodes = c.get<uint32_t>();
  for (uint32_t i = 0; i < episodes; ++i)
    if (!r->meta.add_episodes()->ParseFromString(c.string())) throw std::runtime_error("an unreadable episode");
  r->batch.resize(h.obs_dim, h.act_dim, count);
  for (Matrix* m : fields(r->batch)) c.take(m->data(), sizeof(float) * static_cast<size_t>(m->size()));
  if (!c.done()) throw std::runtime_error("bytes left over after a record's fields");
}

void write_header(std::string& out, const JournalHeader& h) {
  out.append(kMagic, sizeof kMagic);
  put<uint32_t>(out, kVersion);
  put_string(out, h.env_id);
  put<uint32_t>(out, static_cast<uint32_t>(h.obs_dim));
  put<uint32_t>(out, static_cast<uint32_t>(h.act_dim));
}

// Checks a segment's header against what this replay serves; throws naming the file.
void read_header(std::istream& in, const std::string& path, const JournalHeader& h) {
  BinaryReader r(in, path);
  char magic[8];
  r.bytes(magic, sizeof magic, "journal magic");
  if (std::memcmp(magic, kMagic, sizeof magic) != 0) r.fail("not an es-rl replay journal");
  const auto version = r.pod<uint32_t>("journal version");
  if (version != kVersion)
    r.fail("journal format version " + std::to_string(version) + ", this build reads " + std::to_string(kVersion));
  const auto env_size = r.pod<uint32_t>("env id size");
  std::string env_id(std::min<uint32_t>(env_size, 1024), '\0');
  r.bytes(env_id.data(), env_id.size(), "env id");
  const auto obs_dim = r.pod<uint32_t>("obs dim");
  const auto act_dim = r.pod<uint32_t>("act dim");
  if (env_size > 1024 || env_id != h.env_id || static_cast<int>(obs_dim) != h.obs_dim ||
      static_cast<int>(act_dim) != h.act_dim)
    r.fail("a journal of " + env_id + " (obs " + std::to_string(obs_dim) + ", act " + std::to_string(act_dim) +
           "), this replay serves " + h.env_id + " (obs " + std::to_string(h.obs_dim) + ", act " +
           std::to_string(h.act_dim) + ")");
}

// Deletes the segments at prefix numbered up to `through`; returns how many.
size_t remove_segments(const std::string& prefix, uint64_t through) {
  size_t removed = 0;
  for (const uint64_t n : journal_segments(prefix)) {
    if (n > through) break;
    std::error_code ec;
    std::filesystem::remove(segment_path(prefix, n), ec);
    ++removed;
  }
  return removed;
}

}  // namespace

std::vector<uint64_t> journal_segments(const std::string& prefix) {
  const std::filesystem::path p(prefix);
  const std::filesystem::path dir = p.has_parent_path() ? p.parent_path() : ".";
  const std::string stem = p.filename().string() + ".";
  std::vector<uint64_t> numbers;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    const std::string name = entry.path().filename().string();
    if (!name.starts_with(stem) || name.size() == stem.size()) continue;
    const std::string digits = name.substr(stem.size());
    if (!std::all_of(digits.begin(), digits.end(), [](char ch) { return ch >= '0' && ch <= '9'; })) continue;
    numbers.push_back(std::stoull(digits));
  }
  std::sort(numbers.begin(), numbers.end());
  return numbers;
}

size_t remove_journal(const std::string& prefix) { return remove_segments(prefix, UINT64_MAX); }

JournalWriter::JournalWriter(std::string prefix, JournalHeader header)
    : prefix_(std::move(prefix)), header_(std::move(header)) {
  const std::vector<uint64_t> existing = journal_segments(prefix_);
  const uint64_t next = existing.empty() ? 1 : existing.back() + 1;
  if (const std::string error = open_segment(next); !error.empty()) throw std::runtime_error(error);
}

JournalWriter::~JournalWriter() {
  if (fd_ >= 0) ::close(fd_);
}

std::string JournalWriter::open_segment(uint64_t n) {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  segment_ = n;
  const std::string path = segment_path(prefix_, n);
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_APPEND | O_CLOEXEC, 0644);
  if (fd < 0) return "cannot create journal segment " + path + ": " + std::strerror(errno);
  fd_ = fd;
  record_.clear();
  write_header(record_, header_);
  iovec header{.iov_base = record_.data(), .iov_len = record_.size()};
  return write_whole(&header, 1);
}

std::string JournalWriter::write_whole(iovec* pieces, int count) {
  while (count > 0) {
    const ssize_t n = ::writev(fd_, pieces, count);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const std::string error = "journal segment " + segment_path(prefix_, segment_) + ": " + std::strerror(errno);
      ::close(fd_);
      fd_ = -1;
      return error;
    }
    // A short write (a signal, a full disk reached mid-record) goes on after what it took.
    auto left = static_cast<size_t>(n);
    for (; count > 0 && left >= pieces->iov_len; ++pieces, --count) left -= pieces->iov_len;
    if (count > 0) {
      pieces->iov_base = static_cast<char*>(pieces->iov_base) + left;
      pieces->iov_len -= left;
    }
  }
  return "";
}

std::string JournalWriter::append(const std::string& routing_id, const std::string& peer_id, uint64_t incarnation,
                                  int64_t inserted_before, const wire::Transitions& meta,
                                  const TransitionBatch& batch) {
  if (fd_ < 0) return "";  // broken until the next rotate(): the failure was reported when it happened
  record_.clear();
  put<uint32_t>(record_, 0);  // size and CRC, filled in below
  put<uint32_t>(record_, 0);
  put_string(record_, routing_id);
  put_string(record_, peer_id);
  put<uint64_t>(record_, incarnation);
  put<int64_t>(record_, inserted_before);
  put<uint64_t>(record_, meta.sequence());
  put<uint32_t>(record_, static_cast<uint32_t>(batch.size()));
  put<uint64_t>(record_, meta.env_steps());
  put<uint64_t>(record_, meta.policy_version());
  put<double>(record_, meta.ack_wait_s());
  put<uint32_t>(record_, static_cast<uint32_t>(meta.episodes_size()));
  for (const wire::EpisodeStat& e : meta.episodes()) {
    put<uint32_t>(record_, static_cast<uint32_t>(e.ByteSizeLong()));
    e.AppendToString(&record_);
  }
  // The floats go from the batch to the file as they are (writev), without a copy into the record.
  size_t size = record_.size() - 8;
  uint32_t crc = crc32c(record_.data() + 8, size);
  std::array<iovec, 7> pieces;  // the record's head, then the six fields
  size_t used = 0;
  pieces[used++] = {.iov_base = record_.data(), .iov_len = record_.size()};
  for (const Matrix* m : fields(batch)) {
    const size_t bytes = sizeof(float) * static_cast<size_t>(m->size());
    crc = crc32c(m->data(), bytes, crc);
    size += bytes;
    pieces[used++] = {.iov_base = const_cast<float*>(m->data()), .iov_len = bytes};
  }
  const auto size32 = static_cast<uint32_t>(size);
  std::memcpy(record_.data(), &size32, sizeof size32);
  std::memcpy(record_.data() + 4, &crc, sizeof crc);
  return write_whole(pieces.data(), static_cast<int>(used));
}

uint64_t JournalWriter::rotate(std::string* error) {
  const uint64_t closed = segment_;
  *error = open_segment(closed + 1);
  return closed;
}

void JournalWriter::drop_through(uint64_t n) { remove_segments(prefix_, n); }

JournalSummary read_journal(const std::string& prefix, const JournalHeader& header, int64_t from,
                            const std::function<void(JournalRecord&)>& apply) {
  JournalSummary summary;
  int64_t expected = from;
  std::string damage;  // the last segment's, if it ended in a torn or corrupt record
  std::string payload;
  JournalRecord record;
  for (const uint64_t n : journal_segments(prefix)) {
    const std::string path = segment_path(prefix, n);
    std::ifstream in(path, std::ios::binary);
    if (!in) throw std::runtime_error(path + ": cannot open");
    read_header(in, path, header);
    ++summary.segments;
    for (int64_t offset = static_cast<int64_t>(in.tellg());; offset = static_cast<int64_t>(in.tellg())) {
      uint32_t frame[2];
      in.read(reinterpret_cast<char*>(frame), sizeof frame);
      if (in.gcount() == 0) break;  // the segment's end
      const auto where = [&] { return path + ": the record at byte " + std::to_string(offset); };
      if (in.gcount() != sizeof frame || frame[0] > kMaxRecordBytes) {
        damage = where() + " is torn";
        break;
      }
      payload.resize(frame[0]);
      in.read(payload.data(), frame[0]);
      if (static_cast<uint32_t>(in.gcount()) != frame[0]) {
        damage = where() + " is torn";
        break;
      }
      if (crc32c(payload.data(), payload.size()) != frame[1]) {
        damage = where() + " fails its checksum";
        break;
      }
      try {
        decode_record(payload, header, &record);
      } catch (const std::runtime_error& e) {
        damage = where() + ": " + e.what();
        break;
      }
      const int64_t end = record.inserted_before + record.batch.size();
      if (end <= from) continue;  // the snapshot holds it
      if (record.inserted_before != expected) {
        summary.stopped = "the journal goes on at " + std::to_string(record.inserted_before) +
                          " transitions inserted, after " + std::to_string(expected) + " (" +
                          (damage.empty() ? "a segment is missing, or an append failed" : damage) + ")";
        return summary;
      }
      damage.clear();
      apply(record);
      ++summary.batches;
      summary.transitions += record.batch.size();
      expected = end;
    }
  }
  summary.stopped = damage;
  return summary;
}

}  // namespace es
