#pragma once
// A TCP forwarder on loopback between clients and a server, for network faults in tests: cut() closes every
// connection through it (as a cable pulled, or a peer paused past the replay's heartbeat timeout, would), and
// can keep its port closed until reopen(), so that a client reconnects only when the test says. Blocking sockets,
// one thread; meant for the small messages of tests.

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <stdexcept>
#include <string>
#include <thread>
#include <utility>
#include <vector>

namespace es::test {

class TcpProxy {
 public:
  explicit TcpProxy(int upstream_port) : upstream_port_(upstream_port) {
    listen_on(0);
    thread_ = std::thread([this] { loop(); });
  }
  ~TcpProxy() {
    stop_ = true;
    thread_.join();
    close_all();
    if (listener_ >= 0) ::close(listener_);
  }
  std::string endpoint() const { return "tcp://127.0.0.1:" + std::to_string(port_); }
  // Closes every connection; with refuse, new ones are refused until reopen().
  void cut(bool refuse) { command(refuse ? kCutAndRefuse : kCut); }
  // Throws when the port cannot be listened on again (another process took it meanwhile).
  void reopen() {
    command(kReopen);
    if (listener_ < 0) throw std::runtime_error("TcpProxy: cannot listen on port " + std::to_string(port_) + " again");
  }

 private:
  enum Command { kNone, kCut, kCutAndRefuse, kReopen };

  void command(Command c) {
    command_ = c;
    while (command_ != kNone) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }

  void listen_on(int port) {
    listener_ = ::socket(AF_INET, SOCK_STREAM, 0);
    const int one = 1;
    ::setsockopt(listener_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = htons(static_cast<uint16_t>(port));
    if (::bind(listener_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 || ::listen(listener_, 16) != 0)
      throw std::runtime_error("TcpProxy: cannot listen on port " + std::to_string(port));
    socklen_t len = sizeof a;
    ::getsockname(listener_, reinterpret_cast<sockaddr*>(&a), &len);
    port_ = ntohs(a.sin_port);
  }

  int connect_upstream() const {
    const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = htons(static_cast<uint16_t>(upstream_port_));
    if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
      ::close(fd);
      return -1;
    }
    return fd;
  }

  void close_all() {
    for (auto [client, server] : pairs_) {
      ::close(client);
      ::close(server);
    }
    pairs_.clear();
  }

  // Moves what one side sent to the other; false when the connection ended.
  static bool forward(int from, int to) {
    char buffer[65536];
    const ssize_t n = ::read(from, buffer, sizeof buffer);
    if (n <= 0) return false;
    for (ssize_t sent = 0; sent < n;) {
      const ssize_t k = ::write(to, buffer + sent, static_cast<size_t>(n - sent));
      if (k <= 0) return false;
      sent += k;
    }
    return true;
  }

  void loop() {
    while (!stop_) {
      if (command_ != kNone) {
        if (command_ == kCut || command_ == kCutAndRefuse) close_all();
        if (command_ == kCutAndRefuse) {
          ::close(listener_);
          listener_ = -1;
        }
        if (command_ == kReopen && listener_ < 0) {
          try {
            listen_on(port_);
          } catch (const std::runtime_error&) {  // reopen() says so, on the test's thread
            ::close(listener_);
            listener_ = -1;
          }
        }
        command_ = kNone;
      }
      std::vector<pollfd> fds;
      for (auto [client, server] : pairs_) {
        fds.push_back({client, POLLIN, 0});
        fds.push_back({server, POLLIN, 0});
      }
      if (listener_ >= 0) fds.push_back({listener_, POLLIN, 0});
      if (::poll(fds.data(), fds.size(), 5) <= 0) continue;
      std::vector<std::pair<int, int>> alive;
      for (size_t i = 0; i < pairs_.size(); ++i) {
        auto [client, server] = pairs_[i];
        const bool ok = (!fds[2 * i].revents || forward(client, server)) &&
                        (!fds[2 * i + 1].revents || forward(server, client));
        if (ok) {
          alive.emplace_back(client, server);
        } else {
          ::close(client);
          ::close(server);
        }
      }
      pairs_ = std::move(alive);
      if (listener_ >= 0 && fds.back().revents) {
        const int client = ::accept(listener_, nullptr, nullptr);
        const int server = client >= 0 ? connect_upstream() : -1;
        if (server >= 0) pairs_.emplace_back(client, server);
        else if (client >= 0) ::close(client);
      }
    }
  }

  int upstream_port_;
  int port_ = 0;
  int listener_ = -1;
  std::vector<std::pair<int, int>> pairs_;  // (client, upstream)
  std::atomic<Command> command_{kNone};
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace es::test
