#pragma once
// The replay's journal: every batch stored since the last snapshot, appended to a file before its ack is sent, so
// that a replay which dies (kill -9, a crash, the OOM killer) loses nothing it acknowledged: a restore reads the
// snapshot, then the journal's batches after it. Appends go to the page cache, not to the disk (no fsync per
// batch): it outlives the process, not a power cut, which the snapshot's fsync covers.
//
// The journal is a series of segment files, <prefix>.<n>. Each snapshot starts a new segment at the state it
// copies, and the segments before are deleted once that snapshot is written, so the journal holds about one
// snapshot interval of batches. Each record is framed (size, CRC-32C): a record torn by a death mid-write is told
// from a whole one, and reading stops there. docs/protocol.md (section 10) has the layout.

#include <sys/uio.h>

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "common/transition.h"
#include "es.pb.h"

namespace es {

// What a journal is of; a journal of another is refused.
struct JournalHeader {
  std::string env_id;
  int obs_dim = 0;
  int act_dim = 0;
};

// One stored batch as the journal keeps it: whose it was (the actor's routing id, peer id and incarnation), where
// it went (the buffer's total inserted before it), and what ActorTable books of it (meta, without float arrays).
struct JournalRecord {
  std::string routing_id;
  std::string peer_id;
  uint64_t incarnation = 0;
  int64_t inserted_before = 0;
  wire::Transitions meta;
  TransitionBatch batch;
};

// Appends to a new segment, numbered past every one at prefix. Not thread-safe. A failed write (a full disk) is
// returned, and the journal then takes no appends until the next rotate(), so that it never holds a hole: a
// restore stops where the journal ends and says so.
class JournalWriter {
 public:
  // Throws std::runtime_error naming the file when the first segment cannot be created.
  JournalWriter(std::string prefix, JournalHeader header);
  ~JournalWriter();
  JournalWriter(const JournalWriter&) = delete;
  JournalWriter& operator=(const JournalWriter&) = delete;

  // Empty on success, else what failed (and appends stop until rotate()). Allocates nothing once warm.
  std::string append(const std::string& routing_id, const std::string& peer_id, uint64_t incarnation,
                     int64_t inserted_before, const wire::Transitions& meta, const TransitionBatch& batch);
  // Starts the next segment (the state a snapshot copies now is that of the segments up to the one returned).
  // Empty error on success; on failure appends stop until the next rotate.
  uint64_t rotate(std::string* error);
  // Deletes the segments up to and including n, which a written snapshot now holds.
  void drop_through(uint64_t n);
  // Whether appends are being taken (false after a failure, until the next rotate()).
  bool healthy() const { return fd_ >= 0; }
  uint64_t segment() const { return segment_; }

 private:
  std::string open_segment(uint64_t n);  // empty on success
  // Writes the pieces whole (advancing them past a short write); empty on success, else closes the segment.
  std::string write_whole(iovec* pieces, int count);

  std::string prefix_;
  JournalHeader header_;
  uint64_t segment_ = 0;
  int fd_ = -1;
  std::string record_;  // reused for each append
};

// What read_journal applied, and why it stopped if it did not reach the journal's end cleanly.
struct JournalSummary {
  int64_t batches = 0;
  int64_t transitions = 0;
  int segments = 0;
  std::string stopped;  // empty: every record after `from` was applied
};

// The segment files at prefix, oldest first: their numbers.
std::vector<uint64_t> journal_segments(const std::string& prefix);
// Deletes every segment at prefix; returns how many there were.
size_t remove_journal(const std::string& prefix);
// Hands apply() every whole record after `from` transitions inserted (those before are in the snapshot), in
// order. Reading stops at a torn or corrupt record, or at a gap in the inserted counts (a segment missing, or a
// failed append), saying so in the summary. Throws std::runtime_error naming the file when a segment is of
// another env or dimensions, or not a journal.
JournalSummary read_journal(const std::string& prefix, const JournalHeader& header, int64_t from,
                            const std::function<void(JournalRecord&)>& apply);

}  // namespace es
