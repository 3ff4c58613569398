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

// `text` with every byte that does not start a well-formed UTF-8 sequence (no overlongs, no
// surrogates, at most U+10FFFF) replaced by '?': proto3 string fields must be UTF-8, and a
// client cannot parse a reply whose message echoes a user's raw bytes otherwise.
inline std::string ValidUtf8(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  const auto* b = reinterpret_cast<const unsigned char*>(text.data());
  const size_t n = text.size();
  for (size_t i = 0; i < n;) {
    const unsigned char c = b[i];
    size_t len = c < 0x80           ? 1
                 : (c >> 5) == 0x6  ? 2
                 : (c >> 4) == 0xe  ? 3
                 : (c >> 3) == 0x1e ? 4
                                    : 0;
    bool ok = len > 0 && i + len <= n;
    for (size_t k = 1; ok && k < len; ++k) ok = (b[i + k] & 0xc0) == 0x80;
    if (ok && len > 1) {
      uint32_t cp = c & (0xff >> (len + 1));
      for (size_t k = 1; k < len; ++k) cp = (cp << 6) | (b[i + k] & 0x3f);
      const uint32_t min[] = {0, 0, 0x80, 0x800, 0x10000};
      ok = cp >= min[len] && cp <= 0x10ffff && !(cp >= 0xd800 && cp <= 0xdfff);
    }
    if (ok) {
      out.append(text, i, len);
      i += len;
    } else {
      out += '?';
      ++i;
    }
  }
  return out;
}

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
