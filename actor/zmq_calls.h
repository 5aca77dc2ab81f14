#pragma once
// The few ZeroMQ calls whose failure modes es-rl's clients treat alike: a bind or connect that fails (a port taken,
// a malformed endpoint) throws std::runtime_error naming the endpoint, so the process's one error line says which.

#include <string>

#include <zmq.hpp>

namespace es {

void bind_or_throw(zmq::socket_t& socket, const std::string& endpoint);
void connect_or_throw(zmq::socket_t& socket, const std::string& endpoint);

}  // namespace es
