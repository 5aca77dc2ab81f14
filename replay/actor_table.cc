#include "replay/actor_table.h"

#include <algorithm>

namespace es {

ActorRecord* ActorTable::find(const std::string& routing_id) {
  const auto it = actors_.find(routing_id);
  return it == actors_.end() ? nullptr : &it->second;
}

ActorRecord* ActorTable::hello(const std::string& routing_id, const wire::Hello& hello,
                               std::chrono::steady_clock::time_point now) {
  auto it = actors_.find(routing_id);
  if (it == actors_.end()) {
    if (actors_.size() >= kMaxActors) return nullptr;
    it = actors_.emplace(routing_id, ActorRecord{.incarnation = hello.incarnation()}).first;
  }
  ActorRecord& a = it->second;
  // A new incarnation is a restarted actor process: its sequence starts again.
  if (a.incarnation != hello.incarnation()) {
    a.incarnation = hello.incarnation();
    a.last_sequence = 0;
  }
  a.peer_id = hello.peer_id();
  a.accepted = true;
  a.last_seen = now;
  return &a;
}

ActorRecord& ActorTable::restored(const std::string& routing_id, const std::string& peer_id, uint64_t incarnation) {
  ActorRecord& a =
      actors_.try_emplace(routing_id, ActorRecord{.peer_id = peer_id, .incarnation = incarnation}).first->second;
  if (a.incarnation != incarnation) {
    a.incarnation = incarnation;
    a.last_sequence = 0;
  }
  a.last_seen = std::chrono::steady_clock::now();
  return a;
}

const std::string* ActorTable::holder_of(const std::string& peer_id, const std::string& routing_id) const {
  for (const auto& [rid, a] : actors_)
    if (a.accepted && a.peer_id == peer_id && rid != routing_id) return &rid;
  return nullptr;
}

SequenceCheck ActorTable::advance(ActorRecord& actor, uint64_t sequence) {
  if (sequence == 0 || (actor.last_sequence != 0 && sequence <= actor.last_sequence)) return SequenceCheck::kStale;
  const bool gap = actor.last_sequence != 0 && sequence > actor.last_sequence + 1;
  if (gap) {
    actor.lost_batches += sequence - actor.last_sequence - 1;
    lost_batches_ += sequence - actor.last_sequence - 1;
  }
  actor.last_sequence = sequence;
  return gap ? SequenceCheck::kGap : SequenceCheck::kNext;
}

void ActorTable::stored(ActorRecord& actor, const wire::Transitions& batch) {
  actor.transitions += batch.count();
  actor.env_steps = batch.env_steps();
  actor.policy_version = std::max(actor.policy_version, batch.policy_version());
  actor.ack_wait_s = batch.ack_wait_s();
  actor.episodes.insert(actor.episodes.end(), batch.episodes().begin(), batch.episodes().end());
  if (actor.episodes.size() > kMaxEpisodes)
    actor.episodes.erase(actor.episodes.begin(),
                         actor.episodes.begin() + static_cast<std::ptrdiff_t>(actor.episodes.size() - kMaxEpisodes));
}

void ActorTable::report(wire::ReplayStats* stats, std::chrono::steady_clock::time_point now) {
  size_t budget = kMaxEpisodesPerReport;
  for (auto& [routing_id, a] : actors_) {
    const auto idle = now - a.last_seen;
    if (!a.accepted || (idle > kReportWindow && a.episodes.empty())) continue;
    wire::ActorStats* s = stats->add_actors();
    s->set_peer_id(a.peer_id);
    s->set_policy_version(a.policy_version);
    s->set_env_steps(a.env_steps);
    s->set_transitions(a.transitions);
    s->set_last_seen_s(std::chrono::duration<double>(idle).count());
    s->set_ack_wait_s(a.ack_wait_s);
    s->set_lost_batches(a.lost_batches);
    const size_t n = std::min(budget, a.episodes.size());
    for (size_t i = 0; i < n; ++i) *s->add_recent_episodes() = std::move(a.episodes[i]);
    a.episodes.erase(a.episodes.begin(), a.episodes.begin() + static_cast<std::ptrdiff_t>(n));
    budget -= n;
  }
}

void ActorTable::forget_idle(std::chrono::steady_clock::time_point now) {
  std::erase_if(actors_, [&](const auto& entry) {
    return entry.second.held == 0 && now - entry.second.last_seen > kForgetAfter;
  });
}

void ActorTable::save(BinaryWriter& w) const {
  w.pod<uint64_t>(lost_batches_);
  w.pod<uint64_t>(actors_.size());
  for (const auto& [routing_id, a] : actors_) {
    w.string(routing_id);
    w.string(a.peer_id);
    w.pod<uint64_t>(a.incarnation);
    w.pod<uint64_t>(a.last_sequence);
    w.pod<uint64_t>(a.transitions);
    w.pod<uint64_t>(a.env_steps);
    w.pod<uint64_t>(a.policy_version);
    w.pod<uint64_t>(a.lost_batches);
    w.pod<double>(a.ack_wait_s);
  }
}

void ActorTable::load(BinaryReader& r) {
  const auto lost = r.pod<uint64_t>("lost batches");
  const auto count = r.pod<uint64_t>("actor count");
  if (count > kMaxActors) r.fail("snapshot lists " + std::to_string(count) + " actors, over the limit");
  const auto now = std::chrono::steady_clock::now();
  std::map<std::string, ActorRecord> actors;
  for (uint64_t i = 0; i < count; ++i) {
    std::string routing_id = r.string("actor routing id", 1024);
    ActorRecord a;
    a.peer_id = r.string("actor peer id", 1024);
    a.incarnation = r.pod<uint64_t>("actor incarnation");
    a.last_sequence = r.pod<uint64_t>("actor sequence");
    a.transitions = r.pod<uint64_t>("actor transitions");
    a.env_steps = r.pod<uint64_t>("actor env steps");
    a.policy_version = r.pod<uint64_t>("actor policy version");
    a.lost_batches = r.pod<uint64_t>("actor lost batches");
    a.ack_wait_s = r.pod<double>("actor ack wait");
    a.last_seen = now;
    actors.emplace(std::move(routing_id), std::move(a));
  }
  actors_ = std::move(actors);
  lost_batches_ = lost;
}

}  // namespace es
