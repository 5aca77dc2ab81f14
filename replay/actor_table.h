#pragma once
// What the replay knows about each actor, keyed by its routing id: the handshake, the sequence of its batches and
// the counters ReplayStats reports. Sequencing state and counters survive in snapshots, so an actor that carries on
// after a replay restart has its lost batches counted; the handshake does not, so every actor says Hello again.
// The table is bounded (kMaxActors) and forgets actors idle for kForgetAfter. Not thread-safe.

#include <chrono>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "common/binary_io.h"
#include "es.pb.h"

namespace es {

struct ActorRecord {
  std::string peer_id;
  uint64_t incarnation = 0;
  bool accepted = false;        // a Hello was accepted by this process (false when restored from a snapshot)
  uint64_t last_sequence = 0;   // 0: none since the handshake; the next sequence is then taken as it comes
  uint64_t transitions = 0;     // stored from this actor
  uint64_t env_steps = 0;
  uint64_t policy_version = 0;  // newest seen in its stored transitions
  uint64_t lost_batches = 0;    // sequence numbers skipped: batches that never arrived
  double ack_wait_s = 0;
  int held = 0;                 // batches received but not yet stored; their acks are owed
  std::chrono::steady_clock::time_point last_seen;  // its last message (restored: the time of the restore)
  std::vector<wire::EpisodeStat> episodes;  // stored but not yet carried by a SampleReply (at most kMaxEpisodes)
};

enum class SequenceCheck {
  kNext,   // previous + 1, or the first since the handshake
  kGap,    // beyond previous + 1: accepted, the skipped ones counted in lost_batches
  kStale,  // 0, a duplicate or older: refused
};

class ActorTable {
 public:
  static constexpr size_t kMaxActors = 4096;
  static constexpr size_t kMaxEpisodes = 1000;           // per actor, waiting to be reported
  static constexpr size_t kMaxEpisodesPerReport = 10'000;
  static constexpr std::chrono::seconds kReportWindow{30};  // ReplayStats lists actors seen this recently
  static constexpr std::chrono::minutes kForgetAfter{10};

  // The actor behind routing_id, or null.
  ActorRecord* find(const std::string& routing_id);
  // The routing id of another actor holding peer_id (accepted by this process), or null: a second process under
  // the same --actor-id, or the one before a restart.
  const std::string* holder_of(const std::string& peer_id, const std::string& routing_id) const;
  // Accepts a compatible Hello: creates the record (null when the table is full), or resets its sequence if the
  // incarnation is new. A Hello repeating the known incarnation keeps the sequence.
  ActorRecord* hello(const std::string& routing_id, const wire::Hello& hello,
                     std::chrono::steady_clock::time_point now);
  // The record of an actor whose batch a journal holds (replay/journal.h), made as a Hello would but not accepted:
  // the actor says Hello again to the restored replay. A new incarnation starts its sequence again.
  ActorRecord& restored(const std::string& routing_id, const std::string& peer_id, uint64_t incarnation);
  // Checks sequence against the record and, unless stale, advances it (counting any gap).
  SequenceCheck advance(ActorRecord& actor, uint64_t sequence);
  // Books a stored batch: counters, policy version and its finished episodes (the oldest dropped past kMaxEpisodes).
  static void stored(ActorRecord& actor, const wire::Transitions& batch);

  // One ActorStats per accepted actor seen within kReportWindow or holding episodes. Moves up to
  // kMaxEpisodesPerReport episodes out (the rest wait for the next report), so each is reported once and a
  // backlog cannot make a SampleReply oversized.
  void report(wire::ReplayStats* stats, std::chrono::steady_clock::time_point now);
  // Forgets actors idle longer than kForgetAfter with nothing held (a later message from one is told to say Hello).
  void forget_idle(std::chrono::steady_clock::time_point now);
  // Over every actor ever seen, forgotten ones included.
  uint64_t lost_batches() const { return lost_batches_; }
  size_t size() const { return actors_.size(); }
  const std::map<std::string, ActorRecord>& records() const { return actors_; }

  // Sequencing state and counters; episodes, held batches and handshakes are not saved.
  void save(BinaryWriter& w) const;
  void load(BinaryReader& r);

 private:
  std::map<std::string, ActorRecord> actors_;
  uint64_t lost_batches_ = 0;
};

}  // namespace es
