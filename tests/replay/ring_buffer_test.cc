#include "replay/ring_buffer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <sstream>

#include "replay/local_replay.h"
#include "tests/replay/test_util.h"

namespace es {
namespace {

using test::numbered;

TEST(RingBuffer, StoresInOrderAndOverwritesOldestWhenFull) {
  RingBuffer rb(3, 2, 5);
  rb.add(numbered(0, 3));
  EXPECT_EQ(rb.size(), 3);
  rb.add(numbered(3, 4));  // 7 added into 5 slots: 0 and 1 are gone
  EXPECT_EQ(rb.size(), 5);
  EXPECT_EQ(rb.total_added(), 7);
  TransitionBatch out;
  const std::vector<int64_t> idx = {0, 1, 2, 3, 4};
  rb.gather(idx, &out);
  for (int i = 0; i < 5; ++i) {
    const float id = static_cast<float>(i + 2);
    EXPECT_EQ(out.obs(1, i), id);
    EXPECT_EQ(out.action(0, i), -id);
    EXPECT_EQ(out.reward(i), id * 10);
    EXPECT_EQ(out.next_obs(2, i), id + 0.5f);
    EXPECT_EQ(out.terminated(i), (i + 2) % 3 == 0 ? 1.0f : 0.0f);
    EXPECT_EQ(out.truncated(i), (i + 2) % 5 == 0 ? 1.0f : 0.0f);
  }
}

TEST(RingBuffer, ABatchLargerThanTheRingLeavesItsNewestTransitionsInOrder) {
  RingBuffer rb(3, 2, 4);
  rb.add(numbered(0, 3));
  rb.add(numbered(3, 10));  // 13 added into 4 slots, starting mid-ring: 9 to 12 remain
  EXPECT_EQ(rb.size(), 4);
  EXPECT_EQ(rb.total_added(), 13);
  TransitionBatch out;
  rb.gather(std::vector<int64_t>{0, 1, 2, 3}, &out);
  EXPECT_EQ(out.reward, numbered(9, 4).reward);
  EXPECT_EQ(out.obs, numbered(9, 4).obs);
  EXPECT_EQ(out.truncated, numbered(9, 4).truncated);
  rb.add(numbered(13, 1));  // and the oldest (9) goes next
  rb.gather(std::vector<int64_t>{0, 3}, &out);
  EXPECT_EQ(out.reward(0), 100.0f);
  EXPECT_EQ(out.reward(1), 130.0f);
}

TEST(RingBuffer, RefusesMalformedBatchesAndStoresNothing) {
  RingBuffer rb(3, 2, 10);
  TransitionBatch wrong_obs = numbered(0, 2, 4, 2);
  EXPECT_THROW(rb.add(wrong_obs), std::invalid_argument);
  TransitionBatch wrong_act = numbered(0, 2, 3, 1);
  EXPECT_THROW(rb.add(wrong_act), std::invalid_argument);
  TransitionBatch nan = numbered(0, 2);
  nan.next_obs(1, 1) = std::nanf("");
  try {
    rb.add(nan);
    FAIL() << "NaN accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("next_obs[1, transition 1]"), std::string::npos) << e.what();
  }
  TransitionBatch bad_flag = numbered(0, 2);
  bad_flag.terminated(0) = 0.5f;
  EXPECT_THROW(rb.add(bad_flag), std::invalid_argument);
  EXPECT_EQ(rb.size(), 0);
  EXPECT_EQ(rb.total_added(), 0);
}

TEST(RingBuffer, SnapshotRoundTripPreservesOrderAfterWrapping) {
  RingBuffer rb(3, 2, 4);
  rb.add(numbered(0, 6));  // wrapped: holds 2..5 starting mid-ring
  std::stringstream s;
  BinaryWriter w(s);
  rb.save(w);
  RingBuffer restored(3, 2, 4);
  BinaryReader r(s, "test");
  restored.load(r);
  EXPECT_EQ(restored.size(), 4);
  EXPECT_EQ(restored.total_added(), 6);
  TransitionBatch a, b;
  const std::vector<int64_t> idx = {0, 1, 2, 3};
  rb.gather(idx, &a);
  restored.gather(idx, &b);
  test::expect_same_transitions(a, b);
  // The restored ring keeps overwriting the oldest first.
  restored.add(numbered(6, 1));
  restored.gather(std::vector<int64_t>{0}, &b);
  EXPECT_EQ(b.reward(0), 30.0f);
}

TEST(RingBuffer, SnapshotOfOtherDimensionsIsRefused) {
  RingBuffer rb(3, 2, 4);
  rb.add(numbered(0, 2));
  std::stringstream s;
  BinaryWriter w(s);
  rb.save(w);
  RingBuffer other(4, 2, 4);
  BinaryReader r(s, "snap");
  EXPECT_THROW(other.load(r), std::runtime_error);
}

TEST(LocalReplay, SamplesUniformlyAndDeterministically) {
  LocalReplay a(3, 2, 100, 7), b(3, 2, 100, 7);
  TransitionBatch out_a, out_b;
  EXPECT_FALSE(a.next(8, &out_a)) << "must refuse sampling fewer transitions than the batch";
  a.add(numbered(0, 10));
  b.add(numbered(0, 10));
  std::vector<int> counts(10, 0);
  for (int i = 0; i < 2000; ++i) {
    ASSERT_TRUE(a.next(8, &out_a));
    ASSERT_TRUE(b.next(8, &out_b));
    ASSERT_EQ(out_a.reward, out_b.reward);
    for (int j = 0; j < 8; ++j) ++counts[static_cast<int>(out_a.reward(j) / 10)];
  }
  for (int c : counts) EXPECT_NEAR(c, 1600, 200);  // 16000 draws over 10 slots
}

}  // namespace
}  // namespace es
