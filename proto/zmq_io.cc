#include "proto/zmq_io.h"

#include <cerrno>

namespace es::wire {

namespace {

// libzmq fails a call with EINTR when a signal (SIGTERM: stop) interrupts it before it did anything, in any call
// (a non-blocking one too, inside its own poll of the socket's mailbox): it is tried again, so that a signal never
// surfaces as an exception, nor leaves half a multipart message sent or read.
template <typename Call>
auto retried(Call&& call) {
  for (;;) {
    try {
      return call();
    } catch (const zmq::error_t& e) {
      if (e.num() != EINTR) throw;
    }
  }
}

zmq::message_t frame_of(const Envelope& envelope) {
  zmq::message_t frame(envelope.ByteSizeLong());
  envelope.SerializeWithCachedSizesToArray(frame.data<uint8_t>());
  return frame;
}

}  // namespace

std::optional<Received> receive(zmq::socket_t& socket, bool router, std::chrono::milliseconds timeout) {
  zmq::message_t frame;
  if (timeout.count() > 0) {
    socket.set(zmq::sockopt::rcvtimeo, static_cast<int>(timeout.count()));
    try {
      if (!socket.recv(frame, zmq::recv_flags::none)) return std::nullopt;
    } catch (const zmq::error_t& e) {
      if (e.num() != EINTR) throw;
      return std::nullopt;  // the wait ends, so that the caller sees its stop flag
    }
  } else if (!retried([&] { return socket.recv(frame, zmq::recv_flags::dontwait); })) {
    return std::nullopt;
  }
  Received r;
  int frames = 1;
  zmq::message_t payload;
  bool have_payload = false;
  if (router) r.routing_id.assign(frame.data<char>(), frame.size());
  else {
    payload = std::move(frame);
    have_payload = true;
  }
  // Drain every remaining part; exactly one data frame is expected.
  while (socket.get(zmq::sockopt::rcvmore)) {
    zmq::message_t part;
    (void)retried([&] { return socket.recv(part, zmq::recv_flags::none); });
    ++frames;
    if (!have_payload) {
      payload = std::move(part);
      have_payload = true;
    }
  }
  const int expected = router ? 2 : 1;
  if (frames != expected) {
    r.error = "expected " + std::to_string(expected) + " frame(s), got " + std::to_string(frames);
    return r;
  }
  r.bytes = payload.size();
  parse(payload.data(), payload.size(), &r.envelope, &r.error);
  return r;
}

bool receive_frame(zmq::socket_t& socket, zmq::message_t* frame) {
  return retried([&] { return socket.recv(*frame, zmq::recv_flags::dontwait); }).has_value();
}

bool send(zmq::socket_t& socket, const Envelope& envelope, zmq::send_flags flags) {
  zmq::message_t frame = frame_of(envelope);
  return retried([&] { return socket.send(frame, flags); }).has_value();
}

bool send_to(zmq::socket_t& router, const std::string& routing_id, const Envelope& envelope, zmq::send_flags flags) {
  zmq::message_t frame = frame_of(envelope);
  if (!retried([&] { return router.send(zmq::buffer(routing_id), flags | zmq::send_flags::sndmore); })) return false;
  return retried([&] { return router.send(frame, flags); }).has_value();
}

void configure(zmq::socket_t& socket, int send_hwm, int recv_hwm) {
  socket.set(zmq::sockopt::linger, 0);
  // libzmq drops a connection sending more than this; below it, parse() refuses (and the caller counts and logs)
  // anything over kMaxMessageBytes, so an oversized message is reported, not silently cut off.
  socket.set(zmq::sockopt::maxmsgsize, static_cast<int64_t>(4 * kMaxMessageBytes));
  socket.set(zmq::sockopt::sndhwm, send_hwm);
  socket.set(zmq::sockopt::rcvhwm, recv_hwm);
}

}  // namespace es::wire
