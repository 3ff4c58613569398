// One request's bytes to its reply's bytes (HandleRequest), what the server and the request
// fuzzer call. The state the handlers share is in service_state.h; the handlers of each API
// service in its file (health_service.cc, world_service.cc, planner_service.cc,
// mission_service.cc).
#pragma once

#include <string>

#include "dispatcher.h"
#include "insp/service/server.h"
#include "service_state.h"

namespace insp::service {

/// One request's bytes to the reply envelope's bytes (every problem is an error reply):
/// envelope checks, the reply cache of retried requests, admission, the handler. `topic` and
/// `telemetry` are set when the call publishes telemetry.
std::string HandleRequest(const ServerConfig& config, ServiceState& state,
                          const Dispatcher& dispatcher, const std::string& payload,
                          const std::string& client, std::string* topic, std::string* telemetry);

/// An UNAVAILABLE reply envelope to a request not served (the server is stopping), with the
/// request_id of `payload` when it has one.
std::string UnavailableReply(const std::string& payload, const std::string& message);

}  // namespace insp::service
