#include "replay/journal.h"

#include <gtest/gtest.h>
#include <sys/resource.h>

#include <csignal>
#include <filesystem>
#include <fstream>

#include "tests/replay/test_util.h"

namespace es {
namespace {

constexpr int kObs = 3, kAct = 2;
const JournalHeader kHeader{.env_id = "Hopper-v2", .obs_dim = kObs, .act_dim = kAct};

// A directory of its own per test, removed after.
class JournalTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("es_journal_test_" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string prefix() const { return (dir_ / "replay.snap.journal").string(); }
  std::string segment(int n) const {
    char name[32];
    std::snprintf(name, sizeof name, "replay.snap.journal.%06d", n);
    return (dir_ / name).string();
  }
  std::filesystem::path dir_;
};

wire::Transitions meta(uint64_t sequence, int count, int episodes = 0) {
  wire::Transitions m;
  m.set_sequence(sequence);
  m.set_count(static_cast<uint32_t>(count));
  m.set_env_steps(sequence * 10);
  m.set_policy_version(sequence + 5);
  m.set_ack_wait_s(0.25 * static_cast<double>(sequence));
  for (int e = 0; e < episodes; ++e) {
    wire::EpisodeStat* stat = m.add_episodes();
    stat->set_episode_return(12.5 + e);
    stat->set_length(static_cast<uint32_t>(100 + e));
    stat->set_terminated(e % 2 == 0);
  }
  return m;
}

std::vector<JournalRecord> read_all(const std::string& prefix, int64_t from, JournalSummary* summary = nullptr) {
  std::vector<JournalRecord> records;
  const JournalSummary s = read_journal(prefix, kHeader, from, [&](JournalRecord& r) { records.push_back(r); });
  if (summary) *summary = s;
  return records;
}

TEST_F(JournalTest, ReadsBackEveryBatchAsAppendedWithWhoseItWasAndWhatItCarried) {
  {
    JournalWriter w(prefix(), kHeader);
    EXPECT_EQ(w.append("actor-0/a1", "actor-0", 0xa1, 0, meta(1, 4, 2), test::numbered(0, 4)), "");
    EXPECT_EQ(w.append("actor-1/b2", "actor-1", 0xb2, 4, meta(1, 2), test::numbered(4, 2)), "");
    EXPECT_EQ(w.append("actor-0/a1", "actor-0", 0xa1, 6, meta(2, 3), test::numbered(6, 3)), "");
  }
  JournalSummary summary;
  const std::vector<JournalRecord> r = read_all(prefix(), 0, &summary);
  ASSERT_EQ(r.size(), 3u);
  EXPECT_EQ(summary.batches, 3);
  EXPECT_EQ(summary.transitions, 9);
  EXPECT_EQ(summary.segments, 1);
  EXPECT_EQ(summary.stopped, "");
  EXPECT_EQ(r[1].routing_id, "actor-1/b2");
  EXPECT_EQ(r[1].peer_id, "actor-1");
  EXPECT_EQ(r[1].incarnation, 0xb2u);
  EXPECT_EQ(r[2].inserted_before, 6);
  test::expect_same_transitions(r[0].batch, test::numbered(0, 4));
  test::expect_same_transitions(r[2].batch, test::numbered(6, 3));
  EXPECT_EQ(r[0].meta.SerializeAsString(), meta(1, 4, 2).SerializeAsString()) << "sequence, counts and episodes";
}

TEST_F(JournalTest, SkipsWhatTheSnapshotHoldsAndFollowsSegmentsInOrder) {
  JournalWriter w(prefix(), kHeader);
  w.append("a/1", "a", 1, 0, meta(1, 5), test::numbered(0, 5));
  std::string error;
  EXPECT_EQ(w.rotate(&error), 1u);  // a snapshot of the first 5
  EXPECT_EQ(error, "");
  w.append("a/1", "a", 1, 5, meta(2, 5), test::numbered(5, 5));
  w.append("a/1", "a", 1, 10, meta(3, 5), test::numbered(10, 5));
  const std::vector<JournalRecord> after = read_all(prefix(), 5);
  ASSERT_EQ(after.size(), 2u);
  EXPECT_EQ(after[0].meta.sequence(), 2u);
  EXPECT_EQ(read_all(prefix(), 0).size(), 3u) << "with no snapshot, all of it";
  w.drop_through(1);  // the snapshot is written
  EXPECT_EQ(journal_segments(prefix()), std::vector<uint64_t>{2});
  EXPECT_EQ(read_all(prefix(), 5).size(), 2u);
}

TEST_F(JournalTest, ANewWriterStartsASegmentPastTheOnesThere) {
  { JournalWriter(prefix(), kHeader).append("a/1", "a", 1, 0, meta(1, 2), test::numbered(0, 2)); }
  JournalWriter again(prefix(), kHeader);  // the restored replay
  EXPECT_EQ(again.segment(), 2u);
  again.append("a/1", "a", 1, 2, meta(2, 2), test::numbered(2, 2));
  EXPECT_EQ(read_all(prefix(), 0).size(), 2u);
}

// A replay killed mid-append leaves a torn last record: its batch was never acknowledged, and reading stops there.
TEST_F(JournalTest, ATornLastRecordEndsTheReadingAndSaysWhere) {
  {
    JournalWriter w(prefix(), kHeader);
    w.append("a/1", "a", 1, 0, meta(1, 4), test::numbered(0, 4));
    w.append("a/1", "a", 1, 4, meta(2, 4), test::numbered(4, 4));
  }
  const auto size = std::filesystem::file_size(segment(1));
  for (const uintmax_t cut : {size - 1, size - 60, size - 100}) {
    std::filesystem::resize_file(segment(1), cut);
    JournalSummary summary;
    const std::vector<JournalRecord> r = read_all(prefix(), 0, &summary);
    ASSERT_EQ(r.size(), 1u) << "cut to " << cut;
    EXPECT_NE(summary.stopped.find("is torn"), std::string::npos) << summary.stopped;
    EXPECT_NE(summary.stopped.find("replay.snap.journal.000001: the record at byte"), std::string::npos);
  }
  // The restored replay's new segment goes on where the torn record would have: nothing is missing.
  JournalWriter after(prefix(), kHeader);
  after.append("a/2", "a", 2, 4, meta(1, 4), test::numbered(4, 4));
  JournalSummary summary;
  EXPECT_EQ(read_all(prefix(), 0, &summary).size(), 2u);
  EXPECT_EQ(summary.stopped, "");
}

TEST_F(JournalTest, ACorruptRecordOrAGapStopsTheReadingThere) {
  {
    JournalWriter w(prefix(), kHeader);
    w.append("a/1", "a", 1, 0, meta(1, 4), test::numbered(0, 4));
    w.append("a/1", "a", 1, 4, meta(2, 4), test::numbered(4, 4));
    w.append("a/1", "a", 1, 8, meta(3, 4), test::numbered(8, 4));
  }
  const auto size = std::filesystem::file_size(segment(1));
  {
    std::fstream f(segment(1), std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(static_cast<std::streamoff>(size / 2));
    f.put('\x7f');
  }
  JournalSummary summary;
  EXPECT_LT(read_all(prefix(), 0, &summary).size(), 3u);
  EXPECT_NE(summary.stopped.find("fails its checksum"), std::string::npos) << summary.stopped;

  // A later segment that does not go on from where the journal stopped is not applied.
  JournalWriter later(prefix(), kHeader);
  later.append("a/1", "a", 1, 12, meta(4, 4), test::numbered(12, 4));
  const size_t applied = read_all(prefix(), 0, &summary).size();
  EXPECT_LT(applied, 3u);
  EXPECT_NE(summary.stopped.find("the journal goes on at 12 transitions inserted, after"), std::string::npos)
      << summary.stopped;
}

TEST_F(JournalTest, RefusesAJournalOfAnotherEnvOrShape) {
  { JournalWriter(prefix(), {.env_id = "Walker2d-v2", .obs_dim = 17, .act_dim = 6}); }
  try {
    read_all(prefix(), 0);
    FAIL() << "a Walker2d-v2 journal was read as Hopper-v2's";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("a journal of Walker2d-v2 (obs 17, act 6), this replay serves Hopper-v2 "
                                         "(obs 3, act 2)"),
              std::string::npos)
        << e.what();
  }
  std::filesystem::remove(segment(1));
  std::ofstream(segment(1)) << "not a journal at all";
  EXPECT_THROW(read_all(prefix(), 0), std::runtime_error);
}

// A write that fails (a full disk; here the file size limit): the append says so, and the journal takes nothing
// more until its next segment, so that it never holds a hole.
TEST_F(JournalTest, AFailedAppendStopsTheJournalUntilTheNextSegment) {
  JournalWriter w(prefix(), kHeader);
  EXPECT_EQ(w.append("a/1", "a", 1, 0, meta(1, 2), test::numbered(0, 2)), "");
  rlimit before{};
  ASSERT_EQ(::getrlimit(RLIMIT_FSIZE, &before), 0);
  const auto old_handler = std::signal(SIGXFSZ, SIG_IGN);  // EFBIG instead of the signal
  rlimit small = before;
  small.rlim_cur = std::filesystem::file_size(segment(1)) + 100;
  ASSERT_EQ(::setrlimit(RLIMIT_FSIZE, &small), 0);
  const std::string error = w.append("a/1", "a", 1, 2, meta(2, 50), test::numbered(2, 50));
  const bool healthy = w.healthy();
  const std::string silent = w.append("a/1", "a", 1, 52, meta(3, 2), test::numbered(52, 2));
  ::setrlimit(RLIMIT_FSIZE, &before);
  std::signal(SIGXFSZ, old_handler);
  EXPECT_NE(error.find("replay.snap.journal.000001: File too large"), std::string::npos) << error;
  EXPECT_FALSE(healthy);
  EXPECT_EQ(silent, "") << "reported once, when it failed";
  std::string rotated;
  EXPECT_EQ(w.rotate(&rotated), 1u);
  EXPECT_EQ(rotated, "");
  EXPECT_TRUE(w.healthy());
  EXPECT_EQ(w.append("a/1", "a", 1, 54, meta(4, 2), test::numbered(54, 2)), "");
  JournalSummary summary;
  EXPECT_EQ(read_all(prefix(), 0, &summary).size(), 1u) << "the batch before the failure, and no further";
  EXPECT_NE(summary.stopped.find("the journal goes on at 54 transitions inserted, after 2 ("), std::string::npos)
      << summary.stopped;
}

}  // namespace
}  // namespace es
