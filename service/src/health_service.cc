// Health/*: whether the server serves, and since when.
#include <chrono>

#include "insp/v1/health.pb.h"
#include "service_state.h"

namespace insp::service {

void ServiceState::RegisterHealthService(Dispatcher* d) {
  d->Register<v1::HealthCheckRequest, v1::HealthCheckReply>(
      "/insp.v1.Health/Check", [this](const auto&, auto* reply, CallContext&) {
        reply->set_status(v1::HealthCheckReply::SERVING);
        reply->set_api_version(1);
        reply->set_sessions(sessions());
        reply->set_uptime_s(std::chrono::duration<double>(Clock::now() - started_).count());
      });
}

}  // namespace insp::service
