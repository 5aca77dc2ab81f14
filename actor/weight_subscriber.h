#pragma once
// An actor's PolicySource over ZeroMQ: a SUB socket on es-learner's weight publisher. Only the newest message is
// kept (ZMQ_CONFLATE): an actor wants the current weights, not the history. Each message is checked against this
// actor — env, dimensions, algorithm, layer widths, parameter count and values — before it is taken; a mismatch
// is refused, counted and logged, never applied. The layer widths of the first weights taken fix the policy's
// shape (the actor builds its Policy from them, so it needs no --hidden); later weights must have the same.
// A late-joining actor gets the current weights at once, since the publisher re-sends them to every new
// subscription. Versions grow, except that a restarted learner's (a new learner_incarnation) are taken from
// wherever it starts numbering them. Not thread-safe.

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <spdlog/logger.h>
#include <zmq.hpp>

#include "common/seams.h"
#include "proto/wire.h"

namespace es {

class WeightSubscriber final : public PolicySource {
 public:
  WeightSubscriber(zmq::context_t& context, std::string endpoint, const wire::Identity& me,
                   std::shared_ptr<spdlog::logger> log);

  // Waits up to timeout_s for the first weights this actor can take; true once it has them.
  bool wait_first(double timeout_s);
  // input, hidden..., output of the weights taken; empty before the first.
  const std::vector<int>& layer_widths() const { return widths_; }
  // The learner's update count at the newest weights taken (0: its initial, untrained weights).
  uint64_t learner_updates() const { return learner_updates_; }
  // Messages refused for not matching this actor.
  int64_t refused() const { return refused_; }

  // Takes the newest weights waiting, if they fit (waiting up to timeout_s for them); true when some were taken.
  bool poll(double timeout_s = 0);
  std::optional<uint64_t> latest(uint64_t have_version, std::vector<float>* params) override;

 private:
  // Empty when these weights fit this actor (their parameters then decoded into incoming_); otherwise what does not.
  std::string check(const wire::PolicyWeights& w);
  void refuse(const std::string& reason);

  zmq::socket_t socket_;
  std::string endpoint_;
  wire::Hello mine_;
  std::shared_ptr<spdlog::logger> log_;

  std::vector<int> widths_;
  uint64_t version_ = 0;
  uint64_t incarnation_ = 0;         // the learner's whose weights were taken last
  uint64_t handed_incarnation_ = 0;  // the learner's whose weights latest() returned last
  uint64_t learner_updates_ = 0;
  std::vector<float> params_, incoming_;  // taken; being checked
  int64_t refused_ = 0;
  std::string last_refusal_;  // logged once until the reason changes
};

}  // namespace es
