#pragma once
// The few ZeroMQ calls whose failure modes es-rl's clients treat alike. A signal (SIGTERM) interrupts zmq_poll with
// EINTR, which cppzmq throws: here that is a wait that ended early, and the caller's loop checks its stop flag.
// A bind or connect that fails (a port taken, a malformed endpoint) throws std::runtime_error naming the endpoint,
// so the process's one error line says which one.

#include <chrono>
#include <string>

#include <zmq.hpp>

namespace es {

// True when a message is waiting on socket within timeout; false on timeout or a signal.
bool wait_readable(zmq::socket_t& socket, std::chrono::milliseconds timeout);
void bind_or_throw(zmq::socket_t& socket, const std::string& endpoint);
void connect_or_throw(zmq::socket_t& socket, const std::string& endpoint);

}  // namespace es
