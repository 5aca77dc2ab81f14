#pragma once
// Waiting for a peer process that may start later than this one. That is normal at start-up, so the wait says so
// after a second and then rarely, and gives up only when asked to (es-actor's --connect-timeout).

#include <atomic>
#include <functional>
#include <string>

#include <spdlog/logger.h>

namespace es {

// Calls `ready` (which may block for a short slice) until it returns true or `stop` turns true. Logs "waiting for
// <what> (N s so far)" after 1 s, at 30 s and at every doubling after. With timeout_s > 0 it throws
// std::runtime_error("gave up waiting for <what> after <timeout_s> s (--connect-timeout)") once that has passed.
void wait_patiently(const std::function<bool()>& ready, const std::string& what, double timeout_s,
                    const std::atomic<bool>& stop, spdlog::logger& log);

}  // namespace es
