// Helpers the files of the service share: the library's exceptions as status codes (Guard),
// text made safe for a reply, a request's obstacles, bytes fields.
#pragma once

#include <cstring>
#include <stdexcept>
#include <string>

#include "dispatcher.h"
#include "insp/geometry/mesh_io.h"
#include "insp/geometry/world.h"
#include "insp/v1/common.pb.h"
#include "insp/wire/convert.h"

namespace insp::service {

using wire::ValidUtf8;

// An obstacle of a request, validated; INVALID_ARGUMENT naming it.
inline geometry::Ellipsoid FromProto(const v1::Ellipsoid& e, int index) {
  try {
    return wire::FromProto(e, "obstacle " + std::to_string(index));
  } catch (const std::invalid_argument& err) {
    throw RpcError(v1::INVALID_ARGUMENT, err.what());
  }
}

inline std::string Bytes(const void* data, size_t size) {
  std::string out(size, '\0');
  if (size != 0) std::memcpy(out.data(), data, size);
  return out;
}

// Runs f, turning the library's exceptions into status codes.
template <typename F>
void Guard(F&& f) {
  try {
    f();
  } catch (const RpcError&) {
    throw;
  } catch (const geometry::MeshAccessError& e) {
    throw RpcError(v1::PERMISSION_DENIED, e.what());
  } catch (const geometry::MeshLoadError& e) {
    throw RpcError(v1::INVALID_ARGUMENT, e.what());
  } catch (const std::invalid_argument& e) {
    throw RpcError(v1::INVALID_ARGUMENT, e.what());
  } catch (const std::logic_error& e) {
    throw RpcError(v1::FAILED_PRECONDITION, e.what());
  }
}

}  // namespace insp::service
