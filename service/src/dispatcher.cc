#include "dispatcher.h"

#include <google/protobuf/message.h>

namespace insp::service {

std::string MethodPath(const google::protobuf::MethodDescriptor* m) {
  return "/" + m->service()->full_name() + "/" + m->name();
}

const google::protobuf::MethodDescriptor* Dispatcher::Find(const std::string& path) {
  // "/insp.v1.Mission/Step" → service "insp.v1.Mission", method "Step".
  const size_t slash = path.find('/', 1);
  if (path.empty() || path[0] != '/' || slash == std::string::npos)
    throw std::logic_error("not a method path: " + path);
  const google::protobuf::ServiceDescriptor* s =
      google::protobuf::DescriptorPool::generated_pool()->FindServiceByName(
          path.substr(1, slash - 1));
  const google::protobuf::MethodDescriptor* m =
      s ? s->FindMethodByName(path.substr(slash + 1)) : nullptr;
  if (!m) throw std::logic_error("no such method in the protos: " + path);
  return m;
}

void Dispatcher::CheckComplete(const std::vector<std::string>& services) const {
  for (const std::string& name : services) {
    const google::protobuf::ServiceDescriptor* s =
        google::protobuf::DescriptorPool::generated_pool()->FindServiceByName(name);
    if (!s) throw std::logic_error("no such service in the protos: " + name);
    for (int i = 0; i < s->method_count(); ++i) {
      if (!handlers_.count(MethodPath(s->method(i))))
        throw std::logic_error("no handler for " + MethodPath(s->method(i)));
    }
  }
}

std::string Dispatcher::Call(const std::string& path, const std::string& payload,
                             CallContext& context) const {
  const auto it = handlers_.find(path);
  if (it == handlers_.end()) throw RpcError(v1::UNIMPLEMENTED, "unknown method '" + path + "'");
  const google::protobuf::Message* prototype =
      google::protobuf::MessageFactory::generated_factory()->GetPrototype(
          it->second.method->input_type());
  std::unique_ptr<google::protobuf::Message> request(prototype->New());
  if (!request->ParseFromString(payload)) {
    throw RpcError(v1::INVALID_ARGUMENT,
                   "payload is not a valid " + it->second.method->input_type()->full_name());
  }
  std::unique_ptr<google::protobuf::Message> reply(
      google::protobuf::MessageFactory::generated_factory()
          ->GetPrototype(it->second.method->output_type())
          ->New());
  it->second.handler(*request, reply.get(), context);
  return reply->SerializeAsString();
}

}  // namespace insp::service
