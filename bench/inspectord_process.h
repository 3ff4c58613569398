// Shared by the benchmark programs that run inspectord next to them.
#pragma once

#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

extern char** environ;

namespace insp::bench {

/// inspectord as its own process (as deployed), on a free port; its memory and CPU from /proc.
class Inspectord {
 public:
  // `config`: inspectord's YAML; its endpoint should be "tcp://127.0.0.1:*".
  Inspectord(const std::string& binary, const std::string& config) {
    static int count = 0;
    config_ =
        "/tmp/insp-bench-" + std::to_string(::getpid()) + "-" + std::to_string(++count) + ".yaml";
    std::ofstream(config_) << config;
    int fds[2];
    if (::pipe(fds) != 0) throw std::runtime_error("pipe");
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_adddup2(&actions, fds[1], STDOUT_FILENO);
    std::string flag = "--config";
    std::vector<char*> argv = {const_cast<char*>(binary.c_str()), flag.data(), config_.data(),
                               nullptr};
    if (posix_spawn(&pid_, binary.c_str(), &actions, nullptr, argv.data(), environ) != 0)
      throw std::runtime_error("cannot start " + binary);
    posix_spawn_file_actions_destroy(&actions);
    ::close(fds[1]);
    out_ = ::fdopen(fds[0], "r");
    char line[256] = {0};
    if (!std::fgets(line, sizeof line, out_)) throw std::runtime_error(binary + " did not start");
    const std::string text(line), prefix = "inspectord listening on ";
    if (text.rfind(prefix, 0) != 0) throw std::runtime_error("inspectord: " + text);
    endpoint_ = text.substr(prefix.size());
    endpoint_.erase(endpoint_.find_last_not_of("\n\r") + 1);
  }
  ~Inspectord() {
    ::kill(pid_, SIGTERM);
    ::waitpid(pid_, nullptr, 0);
    std::fclose(out_);
    std::remove(config_.c_str());
  }
  const std::string& endpoint() const { return endpoint_; }
  // kB of VmRSS (or VmHWM: the peak) of the server and of its children (solver hosts).
  double Memory(const std::string& field, double* children) const {
    *children = 0.0;
    std::ifstream kids("/proc/" + std::to_string(pid_) + "/task/" + std::to_string(pid_) +
                       "/children");
    int child;
    while (kids >> child) *children += Status(child, field);
    return Status(pid_, field);
  }

  // CPU seconds (user + system) the server and (in *children) its children used so far.
  double CpuSeconds(double* children) const {
    *children = 0.0;
    std::ifstream kids("/proc/" + std::to_string(pid_) + "/task/" + std::to_string(pid_) +
                       "/children");
    int child;
    while (kids >> child) *children += Cpu(child);
    return Cpu(pid_);
  }

 private:
  static double Cpu(int pid) {
    std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
    std::string stat;
    std::getline(in, stat);
    const size_t end = stat.rfind(')');  // after the command name: state, then 11 fields
    if (end == std::string::npos) return 0.0;
    std::istringstream fields(stat.substr(end + 2));
    std::string skip;
    for (int i = 0; i < 11; ++i) fields >> skip;
    double utime = 0.0, stime = 0.0;
    fields >> utime >> stime;
    return (utime + stime) / static_cast<double>(::sysconf(_SC_CLK_TCK));
  }
  static double Status(int pid, const std::string& field) {
    std::ifstream in("/proc/" + std::to_string(pid) + "/status");
    std::string key;
    double kb = 0.0;
    while (in >> key) {
      if (key == field + ":") {
        in >> kb;
        return kb;
      }
    }
    return 0.0;
  }
  std::string config_, endpoint_;
  pid_t pid_ = -1;
  FILE* out_ = nullptr;
};

/// inspectord next to the running program (the default of the benchmarks' --inspectord).
inline std::string InspectordNextToThisProgram() {
  return std::filesystem::read_symlink("/proc/self/exe").parent_path() / "inspectord";
}

}  // namespace insp::bench
