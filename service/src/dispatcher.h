// Maps gRPC-style method paths ("/insp.v1.Mission/Step") to handlers, built from the
// protobuf service descriptors: every method of every service must have a handler (checked
// at start), requests are parsed into the method's input type and replies checked against
// its output type. No switch over method names anywhere.
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>

#include <google/protobuf/descriptor.h>
#include <google/protobuf/message.h>

#include "insp/v1/common.pb.h"

namespace insp::service {

/// An error with a status code, thrown by handlers.
class RpcError : public std::runtime_error {
 public:
  RpcError(v1::Code code, const std::string& message) : std::runtime_error(message), code_(code) {}
  v1::Code code() const { return code_; }

 private:
  v1::Code code_;
};

struct CallContext {
  std::string session;
  std::string request_id;
  std::string client;     // who asks: the CURVE public key, else the peer's address
  std::string telemetry;  // set by a handler: an insp.v1.Telemetry to publish for the session
};

class Dispatcher {
 public:
  using Handler = std::function<void(const google::protobuf::Message& request,
                                     google::protobuf::Message* reply, CallContext& context)>;

  /// Registers the handler of a method; Req and Rep must be the method's input and output.
  template <typename Req, typename Rep>
  void Register(const std::string& path,
                std::function<void(const Req&, Rep*, CallContext&)> handler) {
    const google::protobuf::MethodDescriptor* m = Find(path);
    if (m->input_type() != Req::descriptor() || m->output_type() != Rep::descriptor())
      throw std::logic_error("handler types do not match " + path);
    handlers_[path] = {m, [handler](const google::protobuf::Message& q,
                                    google::protobuf::Message* r, CallContext& c) {
                         handler(static_cast<const Req&>(q), static_cast<Rep*>(r), c);
                       }};
  }

  /// Every method of the given services (by full name) has a handler, else logic_error.
  void CheckComplete(const std::vector<std::string>& services) const;

  /// Parses `payload` as the method's request, runs the handler, serialises the reply.
  /// Throws RpcError (UNIMPLEMENTED for an unknown path, INVALID_ARGUMENT for a payload that
  /// is not the method's request message).
  std::string Call(const std::string& path, const std::string& payload, CallContext& context) const;

 private:
  struct Entry {
    const google::protobuf::MethodDescriptor* method;
    Handler handler;
  };
  static const google::protobuf::MethodDescriptor* Find(const std::string& path);
  std::map<std::string, Entry> handlers_;
};

/// "/package.Service/Method" of a method descriptor.
std::string MethodPath(const google::protobuf::MethodDescriptor* m);

}  // namespace insp::service
