#include "learner/weight_publisher.h"

#include <stdexcept>

#include "actor/zmq_calls.h"
#include "proto/zmq_io.h"

namespace es {

WeightPublisher::WeightPublisher(zmq::context_t& context, const std::string& endpoint, const wire::Identity& me,
                                 const std::vector<int>& layer_widths, std::shared_ptr<spdlog::logger> log)
    : socket_(context, zmq::socket_type::xpub), log_(std::move(log)) {
  wire::configure(socket_);
  socket_.set(zmq::sockopt::xpub_verbose, true);
  bind_or_throw(socket_, endpoint);
  endpoint_ = socket_.get(zmq::sockopt::last_endpoint);
  wire::PolicyWeights& w = *message_.mutable_policy_weights();
  w.set_env_id(me.env_id);
  w.set_obs_dim(static_cast<uint32_t>(me.obs_dim));
  w.set_act_dim(static_cast<uint32_t>(me.act_dim));
  w.set_algo(me.algo);
  w.set_learner_incarnation(wire::random_incarnation());
  for (int width : layer_widths) w.add_layer_widths(static_cast<uint32_t>(width));
}

void WeightPublisher::send() {
  if (!wire::send(socket_, message_, zmq::send_flags::dontwait))
    log_->debug("weights version {} not sent: no subscriber can take it now", version());
}

void WeightPublisher::publish(uint64_t version, int64_t learner_updates, std::span<const float> params) {
  if (version <= this->version())
    throw std::logic_error("weights version " + std::to_string(version) + " after " + std::to_string(this->version()));
  wire::PolicyWeights& w = *message_.mutable_policy_weights();
  w.set_version(version);
  w.set_learner_updates(static_cast<uint64_t>(learner_updates));
  wire::encode_floats(params, w.mutable_params());
  send();
}

int WeightPublisher::poll() {
  int joined = 0;
  zmq::message_t event;
  while (wire::receive_frame(socket_, &event)) {
    // A subscription is the byte 1 and a topic; 0 is an unsubscription.
    if (event.size() >= 1 && event.data<uint8_t>()[0] == 1) ++joined;
  }
  if (joined > 0 && version() > 0) send();
  return joined;
}

}  // namespace es
