#pragma once
// Thin ZeroMQ framing shared by every es-rl socket: one Envelope per message, preceded on ROUTER sockets by the
// peer's routing id. Receiving drains the whole multipart message whatever it holds, so a malformed message
// from one peer is reported and dropped without desynchronizing the socket.

#include <chrono>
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

// Waits up to timeout for a message (zero: takes one only if it is already waiting); nullopt when none came in
// time or a signal (SIGTERM) ended the wait. Waiting inside the receive costs one wakeup on the socket's own
// mailbox, where zmq_poll followed by a receive would check it several times over.
std::optional<Received> receive(zmq::socket_t& socket, bool router, std::chrono::milliseconds timeout = {});

// One frame if one is waiting, whatever it holds (a socket monitor's or an XPUB's event, not an Envelope).
bool receive_frame(zmq::socket_t& socket, zmq::message_t* frame);

// Returns false when the send would block (flags dontwait) or the peer is unroutable. The Envelope is serialized
// straight into the message ZeroMQ sends.
bool send(zmq::socket_t& socket, const Envelope& envelope, zmq::send_flags flags = zmq::send_flags::none);
bool send_to(zmq::socket_t& router, const std::string& routing_id, const Envelope& envelope,
             zmq::send_flags flags = zmq::send_flags::none);

// Sockets are configured alike everywhere: no linger on close (a dead peer must not hang shutdown), a hard
// receive cap in libzmq (4x kMaxMessageBytes, a memory guard), and the given high-water marks.
void configure(zmq::socket_t& socket, int send_hwm = 1000, int recv_hwm = 1000);

}  // namespace es::wire
