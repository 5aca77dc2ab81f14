// proto/wire: TransitionBatch to Transitions and back, one batch or several packed in one message.

#include "proto/wire.h"

#include <gtest/gtest.h>

#include "tests/replay/test_util.h"

namespace es {
namespace {

using test::expect_same_transitions;
using test::numbered;

constexpr int kObs = 3, kAct = 2;

TEST(Wire, AppendedBatchesComeBackAsOneBatchInOrder) {
  wire::Transitions msg;
  wire::encode(numbered(0, 4), &msg);
  wire::append(numbered(4, 3), &msg);
  wire::append(numbered(7, 5), &msg);
  EXPECT_EQ(msg.count(), 12u);
  TransitionBatch out;
  ASSERT_EQ(wire::decode(msg, kObs, kAct, &out), "");
  expect_same_transitions(out, numbered(0, 12));
}

TEST(Wire, EncodeStartsTheMessageOverWhatItHeld) {
  wire::Transitions msg;
  wire::encode(numbered(0, 6), &msg);
  wire::append(numbered(6, 6), &msg);
  wire::encode(numbered(20, 2), &msg);
  TransitionBatch out;
  ASSERT_EQ(wire::decode(msg, kObs, kAct, &out), "");
  expect_same_transitions(out, numbered(20, 2));

  wire::SampleReply reply;
  wire::encode(numbered(0, 6), &reply);
  wire::encode(numbered(30, 3), &reply);
  ASSERT_EQ(wire::decode(reply, kObs, kAct, &out), "");
  TransitionBatch want = numbered(30, 3);
  want.truncated.setZero();  // samples do not carry it
  expect_same_transitions(out, want);
}

TEST(Wire, AFieldShorterThanTheCountIsRefusedNamingIt) {
  wire::Transitions msg;
  wire::encode(numbered(0, 4), &msg);
  msg.mutable_next_obs()->resize(msg.next_obs().size() - 4);
  TransitionBatch out;
  EXPECT_EQ(wire::decode(msg, kObs, kAct, &out), "next_obs has 44 bytes, expected 48 (4 x 3 float32)");
}

}  // namespace
// Two processes of one env id whose models or options differ step differently: their digests say so, and a
// process without an env (digest 0) is compared on the rest alone.
TEST(Wire, HandshakesCompareEnvDigestsWhereBothHaveOne) {
  using namespace wire;
  const Identity base{.role = ROLE_ACTOR, .peer_id = "actor-0", .env_id = "Hopper-v2", .obs_dim = 11, .act_dim = 3};
  Identity a = base, b = base;
  a.env_digest = 0x1a2b;
  b.env_digest = 0x3c4d;
  const std::string why = incompatibility(make_hello(a, 1), make_hello(b, 2));
  EXPECT_NE(why.find("env digest differs: peer has '00003c4d', this process has '00001a2b'"), std::string::npos) << why;
  EXPECT_NE(why.find("another model file"), std::string::npos) << why;
  EXPECT_EQ(incompatibility(make_hello(a, 1), make_hello(a, 2)), "");
  EXPECT_EQ(incompatibility(make_hello(a, 1), make_hello(base, 2)), "");
  EXPECT_EQ(incompatibility(make_hello(base, 1), make_hello(b, 2)), "");
}

}  // namespace es
