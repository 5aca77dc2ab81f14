// proto/zmq_io over a real TCP connection, with signals arriving all the while: a signal (SIGTERM: stop) may
// interrupt libzmq inside any call, which then fails with EINTR having done nothing.

#include "proto/zmq_io.h"

#include <signal.h>
#include <sys/time.h>

#include <atomic>
#include <chrono>

#include <gtest/gtest.h>

namespace es::wire {
namespace {

std::atomic<int64_t> g_signals{0};
void count_signal(int) { g_signals.fetch_add(1, std::memory_order_relaxed); }

// SIGALRM every `period_us` to this thread alone, with a handler that does not restart calls (as a SIGTERM handler
// need not); undone on destruction.
class SignalStorm {
 public:
  explicit SignalStorm(int period_us) {
    struct sigaction action {};
    action.sa_handler = count_signal;  // no SA_RESTART
    sigaction(SIGALRM, &action, &previous_);
    const itimerval timer{.it_interval = {0, period_us}, .it_value = {0, period_us}};
    setitimer(ITIMER_REAL, &timer, nullptr);
  }
  ~SignalStorm() {
    const itimerval off{};
    setitimer(ITIMER_REAL, &off, nullptr);
    sigaction(SIGALRM, &previous_, nullptr);
  }

 private:
  struct sigaction previous_ {};
};

// Every send and receive of a second of traffic, interrupted thousands of times, still delivers each message
// whole and in order, and none throws: libzmq's EINTR is retried, never surfaced.
TEST(ZmqIo, SignalsInterruptNoSendOrReceive) {
  // libzmq's I/O threads start with SIGALRM blocked, so that every signal lands on this thread's calls.
  sigset_t alarm, before;
  sigemptyset(&alarm);
  sigaddset(&alarm, SIGALRM);
  pthread_sigmask(SIG_BLOCK, &alarm, &before);
  zmq::context_t context(1);
  zmq::socket_t router(context, zmq::socket_type::router), dealer(context, zmq::socket_type::dealer);
  configure(router, 100000, 100000);
  configure(dealer, 100000, 100000);
  router.bind("tcp://127.0.0.1:*");
  dealer.set(zmq::sockopt::routing_id, "d");
  dealer.connect(router.get(zmq::sockopt::last_endpoint));
  pthread_sigmask(SIG_SETMASK, &before, nullptr);

  Envelope envelope;
  uint64_t sent = 0, received_at_router = 0, received_at_dealer = 0;
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(1);
  {
    const SignalStorm storm(20);
    while (std::chrono::steady_clock::now() < until) {
      envelope.mutable_insert_ack()->set_sequence(sent + 1);
      if (send(dealer, envelope, zmq::send_flags::dontwait)) ++sent;
      while (auto msg = receive(router, /*router=*/true)) {
        ASSERT_TRUE(msg->error.empty()) << msg->error;
        ASSERT_EQ(msg->routing_id, "d");
        ASSERT_EQ(msg->envelope.insert_ack().sequence(), ++received_at_router);
        ASSERT_TRUE(send_to(router, "d", msg->envelope, zmq::send_flags::dontwait));
      }
      while (auto msg = receive(dealer, /*router=*/false)) {
        ASSERT_TRUE(msg->error.empty()) << msg->error;
        ASSERT_EQ(msg->envelope.insert_ack().sequence(), ++received_at_dealer);
      }
    }
  }
  EXPECT_GT(g_signals.load(), 10000) << "the storm did not reach the calls";
  EXPECT_GT(received_at_dealer, 500u) << "little traffic went both ways";
}

}  // namespace
}  // namespace es::wire
