// Small helpers shared by the insp subcommands.
#pragma once

#include <unistd.h>

#include <cmath>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <sstream>
#include <stdexcept>
#include <string>

#include "rpc_client.h"

namespace insp::ground {

// The CURVE credentials given on insp's command line (--server-key, --key), for every
// connection to inspectord the subcommands make.
inline client::CurveKeys& CommandLineCurve() {
  static client::CurveKeys keys;
  return keys;
}

// A one-line progress bar on stderr (only when stderr is a terminal, so logs stay clean).
class ProgressBar {
 public:
  explicit ProgressBar(bool enabled) : enabled_(enabled && ::isatty(STDERR_FILENO)) {}
  void operator()(const std::string& stage, double f) {
    if (!enabled_) return;
    const int width = 30, filled = static_cast<int>(std::round(f * width));
    std::cerr << "\r" << std::left << std::setw(11) << stage << " [" << std::string(filled, '#')
              << std::string(width - filled, ' ') << "] " << std::right << std::setw(3)
              << static_cast<int>(100 * f) << "%" << std::flush;
  }
  /// A free-form status line in place of the bar.
  void Line(const std::string& text) {
    if (!enabled_) return;
    std::cerr << "\r" << std::left << std::setw(78) << text.substr(0, 78) << std::flush;
  }
  ~ProgressBar() {
    if (enabled_) std::cerr << "\r" << std::string(79, ' ') << "\r" << std::flush;
  }

 private:
  bool enabled_;
};

inline std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot open");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

inline void WriteFile(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
  if (!out) throw std::runtime_error(path + ": cannot write");
}

}  // namespace insp::ground
