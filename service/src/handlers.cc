// One request to its reply (HandleRequest): the envelope's checks, the reply cache of retried
// requests, admission, the handler. The state the handlers share is built here and each API
// service registers its handlers from its own file (health_service.cc, world_service.cc,
// planner_service.cc, mission_service.cc).
#include "handlers.h"

#include "handlers_internal.h"

namespace insp::service {
namespace {

// The start-up scene's owner: no peer is ever called this (ClientOf gives a key or an address).
constexpr const char* kServerOwner = "\x01inspectord";

std::string ErrorReply(const std::string& request_id, v1::Code code, const std::string& message) {
  v1::ReplyEnvelope r;
  r.set_request_id(request_id);
  r.set_code(code);
  r.set_message(ValidUtf8(message));
  return r.SerializeAsString();
}

}  // namespace

std::string HandleRequest(const ServerConfig& config, ServiceState& state,
                          const Dispatcher& dispatcher, const std::string& payload,
                          const std::string& client, std::string* topic, std::string* telemetry) {
  if (payload.size() > config.max_message_bytes) {
    return ErrorReply("", v1::RESOURCE_EXHAUSTED,
                      "request of " + std::to_string(payload.size()) + " bytes exceeds the " +
                          std::to_string(config.max_message_bytes) + "-byte limit");
  }
  v1::RequestEnvelope request;
  if (!request.ParseFromString(payload) || request.method().empty()) {
    return ErrorReply("", v1::INVALID_ARGUMENT,
                      "the frame is not an insp.v1.RequestEnvelope with a method");
  }
  if (request.api_version() != 1) {
    return ErrorReply(request.request_id(), v1::FAILED_PRECONDITION,
                      "api_version " + std::to_string(request.api_version()) +
                          " is not supported (this server speaks 1)");
  }
  v1::ReplyEnvelope reply;
  reply.set_request_id(request.request_id());
  CallContext context{request.session(), request.request_id(), client, {}};
  std::string out;
  try {
    // A retry of a request answered before gets that reply; one whose first copy is still
    // served waits for its reply (a Lazy-Pirate resend on a new socket), not a slot.
    const std::shared_ptr<Session> session =
        request.session().empty() ? nullptr : state.SessionIfAny(request.session());
    ServiceState::Served served;
    if (state.Begin(session, request.request_id(), &served, &out))
      return out;  // the request is not run twice
    // At most max_in_flight_per_session of a session's requests that wait for the session
    // (Step, ReportObstacles, Stop) hold workers at once. Viewers (Watch, Status, Report)
    // never wait for a Step: not counted, so that watching a mission can never get its
    // drone's Step refused.
    const std::string& m = request.method();
    const bool waits = m == "/insp.v1.Mission/Step" || m == "/insp.v1.Mission/ReportObstacles" ||
                       m == "/insp.v1.Mission/Stop";
    const auto admitted = state.Admit(waits ? session : nullptr);
    try {
      reply.set_payload(dispatcher.Call(request.method(), request.payload(), context));
      reply.set_code(v1::OK);
    } catch (const RpcError& e) {
      reply.set_code(e.code());
      reply.set_message(ValidUtf8(e.what()));
    } catch (const std::exception& e) {
      reply.set_code(v1::INTERNAL);
      reply.set_message(ValidUtf8(std::string("internal error: ") + e.what()));
    }
    out = reply.SerializeAsString();
    // Not a transient refusal: the retry of a request refused for load must run.
    served.Finish(out, reply.code() != v1::RESOURCE_EXHAUSTED);
  } catch (const RpcError& e) {  // refused (load, a retry waiting too long): nothing ran
    reply.set_code(e.code());
    reply.set_message(ValidUtf8(e.what()));
    out = reply.SerializeAsString();
  } catch (const std::exception& e) {
    reply.set_code(v1::INTERNAL);
    reply.set_message(ValidUtf8(std::string("internal error: ") + e.what()));
    out = reply.SerializeAsString();
  }
  if (reply.code() == v1::OK && !context.telemetry.empty()) {
    *topic = "telemetry." + request.session();
    *telemetry = context.telemetry;
  }
  return out;
}

std::string UnavailableReply(const std::string& payload, const std::string& message) {
  v1::RequestEnvelope request;
  const std::string id = request.ParseFromString(payload) ? request.request_id() : std::string();
  return ErrorReply(id, v1::UNAVAILABLE, message);
}

ServiceState::ServiceState(const ServerConfig& config) : config_(config) {
  if (!config.mission_log.empty())
    log_ = std::make_unique<mission::MissionLog>(config.mission_log, true);
  if (!config.scene.empty()) {
    default_world_ = CreateFromScene(config.scene, false, kServerOwner, true)->id;
    current_.clear();
  }
}

void ServiceState::Register(Dispatcher* d) {
  RegisterHealthService(d);
  RegisterWorldService(d);
  RegisterPlannerService(d);
  RegisterMissionService(d);
  RegisterFleetService(d);
  d->CheckComplete({"insp.v1.Health", "insp.v1.World", "insp.v1.Planner", "insp.v1.Mission"});
}

}  // namespace insp::service
