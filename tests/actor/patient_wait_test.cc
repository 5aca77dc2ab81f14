#include "actor/patient_wait.h"

#include <gtest/gtest.h>
#include <spdlog/sinks/ostream_sink.h>

#include <chrono>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <thread>

namespace es {
namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// A logger writing "message" lines into `out`.
spdlog::logger logger_into(std::ostringstream& out) {
  auto sink = std::make_shared<spdlog::sinks::ostream_sink_st>(out);
  sink->set_pattern("%v");
  return spdlog::logger("test", sink);
}

// A readiness check that blocks for a 50 ms slice, as a socket poll does, and is ready after `calls` of them.
auto ready_after(int calls, int* made) {
  return [calls, made] {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    return ++*made >= calls;
  };
}

TEST(PatientWait, ReturnsAsSoonAsReadyAndSaysNothingWithinASecond) {
  std::ostringstream out;
  auto log = logger_into(out);
  std::atomic<bool> stop{false};
  int made = 0;
  wait_patiently(ready_after(3, &made), "es-replay at tcp://x:1", /*timeout_s=*/10, stop, log);
  EXPECT_EQ(made, 3);
  EXPECT_EQ(out.str(), "");
}

TEST(PatientWait, SaysWhatItWaitsForAfterASecond) {
  std::ostringstream out;
  auto log = logger_into(out);
  std::atomic<bool> stop{false};
  int made = 0;
  wait_patiently(ready_after(30, &made), "weights from es-learner at tcp://x:2", /*timeout_s=*/0, stop, log);
  EXPECT_EQ(made, 30);
  EXPECT_EQ(out.str(), "waiting for weights from es-learner at tcp://x:2 (1 s so far)\n");
}

TEST(PatientWait, GivesUpAfterItsTimeoutNamingWhatItWaitedFor) {
  std::ostringstream out;
  auto log = logger_into(out);
  std::atomic<bool> stop{false};
  int made = 0;
  const auto start = Clock::now();
  try {
    wait_patiently(ready_after(1000, &made), "es-replay at tcp://x:3", /*timeout_s=*/1, stop, log);
    FAIL() << "returned without being ready";
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "gave up waiting for es-replay at tcp://x:3 after 1 s (--connect-timeout)");
  }
  EXPECT_GE(seconds_since(start), 1.0);
  EXPECT_LT(seconds_since(start), 2.0);
}

TEST(PatientWait, ReturnsWhenStoppedEvenWithoutATimeout) {
  std::ostringstream out;
  auto log = logger_into(out);
  std::atomic<bool> stop{false};
  int made = 0;
  const auto stop_third = [&] {
    if (++made == 3) stop = true;
    return false;
  };
  wait_patiently(stop_third, "es-replay at tcp://x:4", /*timeout_s=*/0, stop, log);
  EXPECT_EQ(made, 3);
}

}  // namespace
}  // namespace es
