#pragma once
// The learner's side of the weights seam: an XPUB socket that actors' SUB sockets connect to. publish() sends
// the acting network's parameters, with what an actor checks them against (env, dimensions, algorithm, layer
// widths). The socket sees every subscription (ZMQ_XPUB_VERBOSE), and poll() re-sends the newest weights when
// one arrives, so a late-joining or restarted actor acts with the current weights at once instead of waiting
// for the next publish. Sends never block: a subscriber that cannot keep up misses old weights, never new ones
// it reads. Not thread-safe.

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include <spdlog/logger.h>
#include <zmq.hpp>

#include "proto/wire.h"

namespace es {

class WeightPublisher {
 public:
  // Binds endpoint; throws std::runtime_error naming it when it cannot (e.g. the port is taken).
  WeightPublisher(zmq::context_t& context, const std::string& endpoint, const wire::Identity& me,
                  const std::vector<int>& layer_widths, std::shared_ptr<spdlog::logger> log);

  // Publishes these parameters as `version` (which must exceed the last one).
  void publish(uint64_t version, int64_t learner_updates, std::span<const float> params);
  // Handles subscriptions waiting; returns how many joined (the newest weights were re-sent if any did).
  int poll();

  uint64_t version() const { return message_.policy_weights().version(); }
  // The endpoint bound, resolved (a "tcp://127.0.0.1:*" bind reports the port it got).
  const std::string& endpoint() const { return endpoint_; }

 private:
  void send();

  zmq::socket_t socket_;
  std::string endpoint_;
  std::shared_ptr<spdlog::logger> log_;
  wire::Envelope message_;  // the newest weights
};

}  // namespace es
