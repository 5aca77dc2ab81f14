#include "replay/actor_table.h"

#include <gtest/gtest.h>

#include <sstream>

#include "proto/wire.h"

namespace es {
namespace {

using Clock = std::chrono::steady_clock;

wire::Hello hello(const std::string& peer_id, uint64_t incarnation) {
  return wire::make_hello({.role = wire::ROLE_ACTOR, .peer_id = peer_id, .env_id = "Test-v0", .obs_dim = 3,
                           .act_dim = 2, .algo = "td3"},
                          incarnation);
}

wire::Transitions batch(uint32_t count, uint64_t env_steps, uint64_t policy_version, int episodes) {
  wire::Transitions t;
  t.set_count(count);
  t.set_env_steps(env_steps);
  t.set_policy_version(policy_version);
  for (int i = 0; i < episodes; ++i) t.add_episodes()->set_episode_return(i);
  return t;
}

TEST(ActorTable, SequencesAdvanceCountGapsAndRefuseStaleOnes) {
  ActorTable table;
  ActorRecord* a = table.hello("a", hello("actor-a", 1), Clock::now());
  ASSERT_NE(a, nullptr);
  EXPECT_EQ(table.advance(*a, 0), SequenceCheck::kStale) << "sequences start at 1";
  EXPECT_EQ(table.advance(*a, 1), SequenceCheck::kNext);
  EXPECT_EQ(table.advance(*a, 2), SequenceCheck::kNext);
  EXPECT_EQ(table.advance(*a, 2), SequenceCheck::kStale) << "duplicate";
  EXPECT_EQ(table.advance(*a, 1), SequenceCheck::kStale) << "older";
  EXPECT_EQ(table.advance(*a, 6), SequenceCheck::kGap);
  EXPECT_EQ(a->lost_batches, 3u);
  EXPECT_EQ(table.lost_batches(), 3u);
  EXPECT_EQ(table.advance(*a, 7), SequenceCheck::kNext);
}

TEST(ActorTable, ANewIncarnationResetsTheSequenceAndTheSameOneKeepsIt) {
  ActorTable table;
  ActorRecord* a = table.hello("a", hello("actor-a", 1), Clock::now());
  table.advance(*a, 1);
  table.advance(*a, 2);
  a = table.hello("a", hello("actor-a", 1), Clock::now());
  EXPECT_EQ(table.advance(*a, 2), SequenceCheck::kStale) << "same process: the sequence carries on";
  a = table.hello("a", hello("actor-a", 2), Clock::now());
  EXPECT_EQ(table.advance(*a, 1), SequenceCheck::kNext) << "restarted process: the sequence starts again";
  // The first sequence after a fresh handshake is taken as it comes: an actor that carries on after a replay
  // restart without a snapshot is not charged for batches this replay never knew of.
  ActorRecord* b = table.hello("b", hello("actor-b", 1), Clock::now());
  EXPECT_EQ(table.advance(*b, 500), SequenceCheck::kNext);
  EXPECT_EQ(table.lost_batches(), 0u);
}

TEST(ActorTable, ReportsRecentActorsAndEachEpisodeOnce) {
  ActorTable table;
  const auto now = Clock::now();
  ActorRecord* a = table.hello("a", hello("actor-a", 1), now);
  table.stored(*a, batch(10, 10, 3, 2));
  table.stored(*a, batch(5, 15, 2, 1));  // an older policy version does not lower the newest seen
  wire::ReplayStats first;
  table.report(&first, now);
  ASSERT_EQ(first.actors_size(), 1);
  EXPECT_EQ(first.actors(0).peer_id(), "actor-a");
  EXPECT_EQ(first.actors(0).transitions(), 15u);
  EXPECT_EQ(first.actors(0).env_steps(), 15u);
  EXPECT_EQ(first.actors(0).policy_version(), 3u);
  EXPECT_EQ(first.actors(0).recent_episodes_size(), 3);
  wire::ReplayStats second;
  table.report(&second, now + std::chrono::seconds(1));
  ASSERT_EQ(second.actors_size(), 1);
  EXPECT_EQ(second.actors(0).recent_episodes_size(), 0) << "episodes are reported once";
  wire::ReplayStats later;
  table.report(&later, now + ActorTable::kReportWindow + std::chrono::seconds(1));
  EXPECT_EQ(later.actors_size(), 0) << "an actor silent for the report window is not listed";
}

TEST(ActorTable, BoundsEpisodesPerActorAndForgetsIdleActors) {
  ActorTable table;
  const auto now = Clock::now();
  ActorRecord* a = table.hello("a", hello("actor-a", 1), now);
  table.stored(*a, batch(1, 1, 0, static_cast<int>(ActorTable::kMaxEpisodes) + 7));
  EXPECT_EQ(a->episodes.size(), ActorTable::kMaxEpisodes);
  EXPECT_EQ(a->episodes.front().episode_return(), 7) << "the oldest are dropped";
  a->held = 1;
  table.forget_idle(now + ActorTable::kForgetAfter + std::chrono::seconds(1));
  EXPECT_NE(table.find("a"), nullptr) << "never forgotten while batches are held";
  table.find("a")->held = 0;
  table.forget_idle(now + ActorTable::kForgetAfter + std::chrono::seconds(1));
  EXPECT_EQ(table.find("a"), nullptr);
}

TEST(ActorTable, SaveLoadKeepsSequencingButNotTheHandshake) {
  ActorTable table;
  ActorRecord* a = table.hello(std::string("\0a", 2), hello("actor-a", 9), Clock::now());
  table.advance(*a, 1);
  table.advance(*a, 4);
  table.stored(*a, batch(10, 100, 5, 1));
  std::stringstream s;
  BinaryWriter w(s);
  table.save(w);
  ActorTable restored;
  BinaryReader r(s, "actors");
  restored.load(r);
  ActorRecord* b = restored.find(std::string("\0a", 2));
  ASSERT_NE(b, nullptr);
  EXPECT_FALSE(b->accepted) << "every actor must say Hello to a restarted replay";
  EXPECT_EQ(b->peer_id, "actor-a");
  EXPECT_EQ(b->incarnation, 9u);
  EXPECT_EQ(b->last_sequence, 4u);
  EXPECT_EQ(b->lost_batches, 2u);
  EXPECT_EQ(b->transitions, 10u);
  EXPECT_EQ(b->policy_version, 5u);
  EXPECT_TRUE(b->episodes.empty());
  EXPECT_EQ(restored.lost_batches(), 2u);
  // The same incarnation carrying on: batches acknowledged after the snapshot show up as a gap.
  b = restored.hello(std::string("\0a", 2), hello("actor-a", 9), Clock::now());
  EXPECT_EQ(restored.advance(*b, 8), SequenceCheck::kGap);
  EXPECT_EQ(restored.lost_batches(), 5u);
}

}  // namespace
}  // namespace es
