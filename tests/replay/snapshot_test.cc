#include "replay/snapshot.h"

#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <numeric>
#include <optional>
#include <sstream>
#include <thread>
#include <vector>

#include "proto/wire.h"
#include "replay/background_snapshot.h"
#include "tests/common/framed_file_util.h"
#include "tests/common/temp_dir.h"
#include "tests/replay/test_util.h"

namespace es {
namespace {

using test::file_bytes;
using test::numbered;
using test::write_reframed;

std::string temp_path(const std::string& name) {
  static const test::TempDir dir("es_snapshot_test");  // removed when the process exits
  return (dir.path() / name).string();
}

ReplayShape shape(int64_t capacity = 8, uint32_t env_digest = 0x1234abcd) {
  return {.env_id = "Test-v0", .obs_dim = 3, .act_dim = 2, .env_digest = env_digest, .capacity = capacity,
          .limiter = {.min_size_to_sample = 2, .samples_per_insert = 4, .error_buffer = 64}};
}

// A state with wrapped contents (13 transitions into 8 slots) and every counter set.
ReplayState filled_state() {
  ReplayState s(shape());
  s.buffer.add(numbered(0, 5));
  s.buffer.add(numbered(5, 8));
  s.limiter.inserted(13);
  s.limiter.sampled(40);
  ActorRecord* a = s.actors.hello("rid-a", wire::make_hello({.role = wire::ROLE_ACTOR, .peer_id = "actor-a"}, 7),
                                  std::chrono::steady_clock::now());
  s.actors.advance(*a, 1);
  s.actors.advance(*a, 3);
  s.refusals.add(Refusal::kBadBatch);
  s.refusals.add(Refusal::kBadBatch);
  s.refusals.add(Refusal::kFraming);
  s.sampled = 40;
  s.insert_wait_s = 1.5;
  s.sample_wait_s = 2.5;
  s.finished_by = 0xfeedf00d12345678;
  return s;
}

TransitionBatch contents(const RingBuffer& b) {
  std::vector<int64_t> all(static_cast<size_t>(b.size()));
  std::iota(all.begin(), all.end(), 0);
  TransitionBatch out;
  b.gather(all, &out);
  return out;
}

void expect_refused(const std::string& path, const ReplayShape& s, const std::string& needle) {
  try {
    read_snapshot(path, s);
    FAIL() << "snapshot accepted; expected an error containing '" << needle << "'";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << "the error names the file: " << e.what();
  }
}

TEST(Snapshot, RoundTripsAWrappedBufferAndEveryCounter) {
  const std::string path = temp_path("round_trip.snap");
  const ReplayState original = filled_state();
  write_snapshot(path, original);
  EXPECT_FALSE(std::filesystem::exists(path + ".tmp"));
  ReplayState restored = read_snapshot(path, shape());
  EXPECT_EQ(restored.buffer.size(), 8);
  EXPECT_EQ(restored.buffer.total_added(), 13);
  const TransitionBatch a = contents(original.buffer), b = contents(restored.buffer);
  test::expect_same_transitions(a, b);
  EXPECT_EQ(b.reward(0), 50.0f) << "oldest first: transitions 5..12 survive";
  EXPECT_EQ(restored.limiter.inserts(), 13);
  EXPECT_EQ(restored.limiter.samples(), 40);
  ASSERT_NE(restored.actors.find("rid-a"), nullptr);
  EXPECT_EQ(restored.actors.find("rid-a")->last_sequence, 3u);
  EXPECT_EQ(restored.actors.lost_batches(), 1u);
  EXPECT_EQ(restored.refusals.total, 3u);
  EXPECT_EQ(restored.refusals[Refusal::kBadBatch], 2u);
  EXPECT_EQ(restored.sampled, 40u);
  EXPECT_EQ(restored.insert_wait_s, 1.5);
  EXPECT_EQ(restored.sample_wait_s, 2.5);
  EXPECT_EQ(restored.finished_by, std::optional<uint64_t>(0xfeedf00d12345678));
  // The restored ring keeps overwriting the oldest.
  restored.buffer.add(numbered(13, 1));
  EXPECT_EQ(contents(restored.buffer).reward(0), 60.0f);
}

TEST(Snapshot, RefusesACorruptByte) {
  const std::string path = temp_path("corrupt.snap");
  write_snapshot(path, filled_state());
  {
    std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(static_cast<std::streamoff>(std::filesystem::file_size(path) / 2));
    f.put('\x5a');
  }
  expect_refused(path, shape(), "checksum");
}

TEST(Snapshot, RefusesATruncatedFile) {
  const std::string path = temp_path("truncated.snap");
  write_snapshot(path, filled_state());
  std::filesystem::resize_file(path, std::filesystem::file_size(path) - 10);
  expect_refused(path, shape(), "truncated");
}

TEST(Snapshot, RefusesAForeignFileOtherDimensionsEnvOrCapacity) {
  const std::string path = temp_path("shape.snap");
  write_snapshot(path, filled_state());
  ReplayShape other_obs = shape();
  other_obs.obs_dim = 4;
  expect_refused(path, other_obs, "obs 3 / act 2");
  ReplayShape other_env = shape();
  other_env.env_id = "Other-v0";
  expect_refused(path, other_env, "env 'Test-v0'");
  expect_refused(path, shape(4), "holds 8 transitions; capacity is 4");
  EXPECT_EQ(read_snapshot(path, shape(100)).buffer.size(), 8) << "a larger capacity takes a smaller snapshot";
  const std::string foreign = temp_path("foreign.snap");
  const auto text = [](std::string t) { return [t](BinaryWriter& w) { w.string(t); }; };
  write_framed_file(foreign, "ESCKPT", kSnapshotVersion, text("not a replay"));
  expect_refused(foreign, shape(), "wrong magic");
  write_framed_file(foreign, "ESREPLAY", kSnapshotVersion + 1, text("from the future"));
  expect_refused(foreign, shape(), "format version");
  expect_refused(temp_path("missing.snap"), shape(), "cannot open");
}

TEST(Snapshot, RefusesTrailingBytes) {
  const std::string path = temp_path("trailing.snap");
  write_snapshot(path, filled_state());
  write_reframed(path, file_bytes(path) + "extra", kSnapshotVersion);  // five bytes more, inside the frame
  expect_refused(path, shape(), "5 bytes left over");
}

TEST(Snapshot, RefusesAnotherEnvsTransitionsUnlessAcceptedAndComparesNoUnknownDigest) {
  const std::string path = temp_path("digest.snap");
  write_snapshot(path, filled_state());
  EXPECT_EQ(read_snapshot(path, shape()).env_digest, 0x1234abcdu);
  expect_refused(path, shape(8, 0x99), "comes from an env of digest 1234abcd, this process's has 00000099");
  expect_refused(path, shape(8, 0x99), "--accept-env-change");
  EXPECT_EQ(read_snapshot(path, shape(8, 0x99), /*accept_env_change=*/true).env_digest, 0x1234abcdu)
      << "accepted, the state says whose transitions it holds";
  EXPECT_EQ(read_snapshot(path, shape(8, 0)).buffer.size(), 8) << "a replay that knows no digest compares none";
}

TEST(Snapshot, ReadsOlderVersionsWithoutTheRunsEndOrTheDigest) {
  const std::string path = temp_path("old.snap");
  write_snapshot(path, filled_state());
  // Version 2 had no run's end: the last 9 bytes (u8 finished, u64 by whom) go.
  std::string file = file_bytes(path);
  file.resize(file.size() - 9);
  write_reframed(path, file, 2);
  const ReplayState v2 = read_snapshot(path, shape());
  EXPECT_FALSE(v2.finished_by.has_value()) << "an older replay's run was not finished";
  EXPECT_EQ(v2.env_digest, 0x1234abcdu);
  EXPECT_EQ(v2.sample_wait_s, 2.5);
  // Version 1 had no digest either: the 4 bytes after the env id (u64 length, then "Test-v0") go.
  file.erase(test::kFrameHeaderBytes + 8 + 7, 4);
  write_reframed(path, file, 1);
  const ReplayState v1 = read_snapshot(path, shape(8, 0x99));
  EXPECT_EQ(v1.env_digest, 0u);
  EXPECT_EQ(v1.buffer.total_added(), 13);
  EXPECT_EQ(v1.sampled, 40u);
  EXPECT_FALSE(v1.finished_by.has_value());
}

TEST(Snapshot, AnEmptyReplayRoundTrips) {
  const std::string path = temp_path("empty.snap");
  write_snapshot(path, ReplayState(shape()));
  const ReplayState restored = read_snapshot(path, shape());
  EXPECT_EQ(restored.buffer.size(), 0);
  EXPECT_EQ(restored.actors.size(), 0u);
  EXPECT_FALSE(restored.finished_by.has_value());
}

// The children of this process, by /proc (a BackgroundSnapshot keeps its child's pid to itself).
std::vector<pid_t> children() {
  std::vector<pid_t> out;
  for (const auto& entry : std::filesystem::directory_iterator("/proc")) {
    const std::string name = entry.path().filename().string();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    std::ifstream stat(entry.path() / "stat");
    std::string line;
    if (!std::getline(stat, line) || line.rfind(')') == std::string::npos) continue;
    std::istringstream after(line.substr(line.rfind(')') + 2));
    char state = 0;
    pid_t ppid = 0;
    after >> state >> ppid;
    if (ppid == ::getpid() && state != 'Z') out.push_back(std::stoi(name));
  }
  return out;
}

// The writer is background work: its child runs niced below the replay, so that the learner and actors sharing
// its cores go first. Here the child is held at its first step (its .tmp is a FIFO nobody reads).
TEST(BackgroundSnapshot, ItsChildRunsNicedBelowTheReplayAndCancelEndsIt) {
  const std::string path = temp_path("held.snap");
  ASSERT_EQ(::mkfifo((path + ".tmp").c_str(), 0600), 0);
  BackgroundSnapshot snapshot;
  snapshot.start(path, filled_state());
  ASSERT_TRUE(snapshot.running());
  const std::vector<pid_t> held = children();
  ASSERT_EQ(held.size(), 1u);
  const int replay_nice = ::getpriority(PRIO_PROCESS, 0);
  const int expected = std::min(replay_nice + kSnapshotNiceIncrement, 19);
  int child_nice = replay_nice;
  for (int i = 0; i < 2000 && child_nice != expected; ++i) {  // set by the child after the fork
    child_nice = ::getpriority(PRIO_PROCESS, static_cast<id_t>(held[0]));
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  EXPECT_EQ(child_nice, expected);
  EXPECT_FALSE(snapshot.poll().has_value()) << "the held child ended";
  snapshot.cancel();
  EXPECT_FALSE(snapshot.running());
  EXPECT_TRUE(children().empty());
  EXPECT_FALSE(std::filesystem::exists(path)) << "a cancelled snapshot left a file";
}

}  // namespace
}  // namespace es
