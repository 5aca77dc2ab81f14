#include "actor/weight_subscriber.h"

#include "actor/zmq_calls.h"
#include "common/policy.h"
#include "proto/zmq_io.h"

namespace es {

WeightSubscriber::WeightSubscriber(zmq::context_t& context, std::string endpoint, const wire::Identity& me,
                                   std::shared_ptr<spdlog::logger> log)
    : socket_(context, zmq::socket_type::sub),
      endpoint_(std::move(endpoint)),
      mine_(wire::make_hello(me, 0)),
      log_(std::move(log)) {
  wire::configure(socket_);
  socket_.set(zmq::sockopt::conflate, true);
  socket_.set(zmq::sockopt::subscribe, "");
  connect_or_throw(socket_, endpoint_);
}

void WeightSubscriber::refuse(const std::string& reason) {
  ++refused_;
  if (reason == last_refusal_) return;
  last_refusal_ = reason;
  log_->error("refused weights from the learner at {}: {}", endpoint_, reason);
}

std::string WeightSubscriber::check(const wire::PolicyWeights& w) {
  const std::string identity = wire::incompatibility(
      mine_, wire::make_hello({.env_id = w.env_id(), .obs_dim = static_cast<int>(w.obs_dim()),
                               .act_dim = static_cast<int>(w.act_dim()), .algo = w.algo()},
                              0));
  if (!identity.empty()) return identity;
  const std::vector<int> widths(w.layer_widths().begin(), w.layer_widths().end());
  const auto joined = [](const std::vector<int>& v) {
    std::string s;
    for (int x : v) {
      if (!s.empty()) s += '-';
      s += std::to_string(x);
    }
    return s;
  };
  if (!widths_.empty() && widths != widths_)
    return "layer widths " + joined(widths) + " differ from the policy's " + joined(widths_);
  if (widths.empty() || widths.front() != static_cast<int>(mine_.obs_dim()))
    return "layer widths " + joined(widths) + " do not start with obs_dim " + std::to_string(mine_.obs_dim());
  try {
    const nn::MlpSpec spec = policy_spec_from_widths(widths, static_cast<int>(mine_.act_dim()));
    return wire::decode_floats(w.params(), static_cast<size_t>(nn::parameter_count(spec)), &incoming_);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
}

bool WeightSubscriber::poll(double timeout_s) {
  auto received =
      wire::receive(socket_, /*router=*/false, std::chrono::milliseconds(static_cast<int64_t>(timeout_s * 1000)));
  if (!received) return false;
  if (!received->error.empty()) {
    refuse(received->error);
    return false;
  }
  if (!received->envelope.has_policy_weights()) {
    refuse("a message that is not PolicyWeights");
    return false;
  }
  const wire::PolicyWeights& w = received->envelope.policy_weights();
  // A restarted learner numbers its weights from its checkpoint's updates again: a new incarnation starts over.
  const bool restarted = version_ != 0 && w.learner_incarnation() != incarnation_;
  if (w.version() <= version_ && !restarted) {
    if (w.version() < version_)
      refuse("version " + std::to_string(w.version()) + " is older than the " + std::to_string(version_) + " held");
    return false;
  }
  if (const std::string reason = check(w); !reason.empty()) {
    refuse(reason);
    return false;
  }
  if (restarted)
    log_->info("weights from a restarted learner: version {} (learner update {}) after version {}", w.version(),
               w.learner_updates(), version_);
  if (widths_.empty()) widths_.assign(w.layer_widths().begin(), w.layer_widths().end());
  std::swap(params_, incoming_);
  incarnation_ = w.learner_incarnation();
  version_ = w.version();
  learner_updates_ = w.learner_updates();
  return true;
}

bool WeightSubscriber::wait_first(double timeout_s) {
  if (version_ == 0) poll(timeout_s);
  return version_ != 0;
}

std::optional<uint64_t> WeightSubscriber::latest(uint64_t have_version, std::vector<float>* params) {
  poll();
  const bool restarted = version_ != 0 && incarnation_ != handed_incarnation_;
  if (version_ <= have_version && !restarted) return std::nullopt;
  handed_incarnation_ = incarnation_;
  *params = params_;
  return version_;
}

}  // namespace es
