// What the file-format fuzz targets share: the check that ends a run as a crash, and the format
// an input's first byte picks.
#pragma once

#include <cstddef>
#include <cstdint>

namespace insp::fuzz {

// A broken invariant: a crash libFuzzer keeps (fuzz/run.sh reads its stack).
inline void Check(bool ok) {
  if (!ok) __builtin_trap();
}

template <size_t N>
const char* FormatOf(const char* const (&formats)[N], uint8_t first_byte) {
  return formats[first_byte % N];
}

}  // namespace insp::fuzz
