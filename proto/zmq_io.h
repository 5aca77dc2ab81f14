#pragma once
// Thin ZeroMQ framing shared by every es-rl socket: one Envelope per message, preceded on ROUTER sockets by the
// peer's routing id. Receiving drains the whole multipart message whatever it holds, so a malformed message
// from one peer is reported and dropped without desynchronizing the socket.

#include <optional>
#include <string>

#include <zmq.hpp>

#include "proto/wire.h"

namespace es::wire {

struct Received {
  std::string routing_id;  // set on ROUTER sockets
  Envelope envelope;       // valid when error is empty
  std::string error;       // why the message was refused (oversized, unparsable, wrong framing)
  size_t bytes = 0;
};

// Non-blocking unless flags say otherwise; nullopt when no message is waiting.
std::optional<Received> receive(zmq::socket_t& socket, bool router, zmq::recv_flags flags = zmq::recv_flags::dontwait);

// Returns false when the send would block (flags dontwait) or the peer is unroutable.
bool send(zmq::socket_t& socket, const Envelope& envelope, zmq::send_flags flags = zmq::send_flags::none);
bool send_to(zmq::socket_t& router, const std::string& routing_id, const Envelope& envelope,
             zmq::send_flags flags = zmq::send_flags::none);

// Sockets are configured alike everywhere: no linger on close (a dead peer must not hang shutdown), a hard
// receive cap in libzmq (4x kMaxMessageBytes, a memory guard), and the given high-water marks.
void configure(zmq::socket_t& socket, int send_hwm = 1000, int recv_hwm = 1000);

}  // namespace es::wire
