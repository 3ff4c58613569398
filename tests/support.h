// Shared by the tests over real processes and sockets: spawning children, an inspectord on
// free loopback ports, and a minimal ZWS2.0 WebSocket client.
#pragma once

#include <arpa/inet.h>
#include <netinet/in.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "insp/v1/common.pb.h"
#include "insp/v1/mission.pb.h"

extern char** environ;

namespace insp::test {

// A Mission/Step envelope: at rest at the mission's home (z raised by z_offset) at time t.
insp::v1::RequestEnvelope StepEnvelope(const std::string& session, const std::string& id,
                                       const insp::v1::StartReply& started, double t,
                                       double z_offset = 0.0) {
  insp::v1::StepRequest step;
  step.set_time_s(t);
  *step.mutable_state()->mutable_position() = started.home();
  step.mutable_state()->mutable_position()->set_z(started.home().z() + z_offset);
  step.mutable_state()->mutable_velocity();
  insp::v1::RequestEnvelope e;
  e.set_method("/insp.v1.Mission/Step");
  e.set_request_id(id);
  e.set_session(session);
  e.set_api_version(1);
  e.set_payload(step.SerializeAsString());
  return e;
}

inline pid_t Spawn(std::vector<std::string> args, int stdout_fd = -1, int stderr_fd = -1) {
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  if (stdout_fd >= 0) posix_spawn_file_actions_adddup2(&actions, stdout_fd, STDOUT_FILENO);
  if (stderr_fd >= 0) posix_spawn_file_actions_adddup2(&actions, stderr_fd, STDERR_FILENO);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  return rc == 0 ? pid : -1;
}

inline int Wait(pid_t pid) {
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

// The processes whose parent is `parent` (from /proc/PID/stat), e.g. inspectord's solver hosts.
inline std::vector<pid_t> ChildrenOf(pid_t parent) {
  std::vector<pid_t> children;
  for (const auto& entry : std::filesystem::directory_iterator("/proc")) {
    const std::string name = entry.path().filename().string();
    if (name.empty() || name.find_first_not_of("0123456789") != std::string::npos) continue;
    std::ifstream in(entry.path() / "stat");
    std::string stat;
    std::getline(in, stat);
    const size_t end = stat.rfind(')');  // the command name may hold spaces and parentheses
    if (end == std::string::npos) continue;
    char state = 0;
    int ppid = 0;
    if (std::sscanf(stat.c_str() + end + 1, " %c %d", &state, &ppid) == 2 && ppid == parent)
      children.push_back(static_cast<pid_t>(std::stoi(name)));
  }
  return children;
}

// Processes stopped (SIGSTOP) while this lives, e.g. inspectord's solver hosts to hold a Step
// in flight deterministically; continued when it goes or on Release.
class Frozen {
 public:
  explicit Frozen(std::vector<pid_t> pids) : pids_(std::move(pids)) {
    for (pid_t p : pids_) kill(p, SIGSTOP);
  }
  ~Frozen() { Release(); }
  Frozen(const Frozen&) = delete;
  Frozen& operator=(const Frozen&) = delete;
  void Release() {
    for (pid_t p : pids_) kill(p, SIGCONT);
    pids_.clear();
  }

 private:
  std::vector<pid_t> pids_;
};

// inspectord with a given config, killed at the end; its endpoints from its first lines.
class Daemon {
 public:
  // `config`: YAML with endpoint, ws_endpoint and pub_endpoint (each may be "…:*").
  explicit Daemon(const std::string& config) {
    static int count = 0;
    config_ =
        std::filesystem::temp_directory_path() /
        ("inspectord-test-" + std::to_string(getpid()) + "-" + std::to_string(++count) + ".yaml");
    std::ofstream(config_) << config;
    int fds[2];
    if (pipe(fds) != 0) throw std::runtime_error("pipe");
    pid_ = Spawn({INSPECTORD, "--config", config_.string()}, fds[1]);
    close(fds[1]);
    out_ = fdopen(fds[0], "r");
    char line[256] = {0};
    if (pid_ < 0 || !fgets(line, sizeof line, out_))
      throw std::runtime_error("inspectord did not start");
    const std::string text(line);
    const std::string prefix = "inspectord listening on ";
    if (text.rfind(prefix, 0) != 0) throw std::runtime_error("unexpected: " + text);
    endpoint_ = text.substr(prefix.size());
    endpoint_.erase(endpoint_.find_last_not_of("\n\r") + 1);
    if (!fgets(line, sizeof line, out_)) throw std::runtime_error("no ws endpoint line");
    const std::string ws(line), ws_prefix = "inspectord ws on ";
    if (ws.rfind(ws_prefix, 0) != 0) throw std::runtime_error("unexpected: " + ws);
    ws_endpoint_ = ws.substr(ws_prefix.size());
    ws_endpoint_.erase(ws_endpoint_.find_last_not_of("\n\r") + 1);
    if (!fgets(line, sizeof line, out_)) throw std::runtime_error("no telemetry line");
    const std::string pub(line), pub_prefix = "inspectord telemetry on ";
    if (pub.rfind(pub_prefix, 0) != 0) throw std::runtime_error("unexpected: " + pub);
    pub_endpoint_ = pub.substr(pub_prefix.size());
    pub_endpoint_.erase(pub_endpoint_.find_last_not_of("\n\r") + 1);
  }
  ~Daemon() {
    if (pid_ > 0) {
      kill(pid_, SIGKILL);
      Wait(pid_);
    }
    if (out_) fclose(out_);
    std::filesystem::remove(config_);
  }
  const std::string& endpoint() const { return endpoint_; }
  const std::string& ws_endpoint() const { return ws_endpoint_; }
  const std::string& pub_endpoint() const { return pub_endpoint_; }
  pid_t pid() const { return pid_; }
  // kill -9, as a crash or a power cut would: nothing is flushed or closed.
  void Kill() {
    kill(pid_, SIGKILL);
    Wait(pid_);
    pid_ = -1;
  }
  // SIGTERM; returns the exit status and what it printed after the first line.
  int Terminate(std::string* rest) {
    kill(pid_, SIGTERM);
    const int status = Wait(pid_);
    pid_ = -1;
    char line[256];
    while (fgets(line, sizeof line, out_)) *rest += line;
    return status;
  }

 private:
  std::filesystem::path config_;
  pid_t pid_ = -1;
  FILE* out_ = nullptr;
  std::string endpoint_, ws_endpoint_, pub_endpoint_;
};

// A minimal WebSocket client speaking ZWS2.0 (libzmq's ws transport): the HTTP upgrade with
// the subprotocol, then one masked binary message per ZMTP frame, its first byte the flags
// (1 = more, 2 = command). ZWS2.0 has no mechanism handshake: each side's first message is
// its routing id (empty here), then the messages.
class ZwsClient {
 public:
  explicit ZwsClient(const std::string& endpoint) {
    // ws://127.0.0.1:PORT
    const size_t colon = endpoint.rfind(':');
    const int port = std::stoi(endpoint.substr(colon + 1));
    fd_ = socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_port = htons(static_cast<uint16_t>(port));
    inet_pton(AF_INET, "127.0.0.1", &addr.sin_addr);
    if (connect(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0)
      throw std::runtime_error("cannot connect to " + endpoint);
    timeval tv{5, 0};
    setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
    const std::string request =
        "GET / HTTP/1.1\r\nHost: 127.0.0.1:" + std::to_string(port) +
        "\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
        "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n"
        "Sec-WebSocket-Protocol: ZWS2.0\r\n\r\n";
    WriteAll(request);
    std::string response;
    char c;
    while (response.find("\r\n\r\n") == std::string::npos && read(fd_, &c, 1) == 1) response += c;
    if (response.find(" 101 ") == std::string::npos)
      throw std::runtime_error("no WebSocket upgrade: " + response);
  }
  ~ZwsClient() { close(fd_); }

  void Send(uint8_t flags, const std::string& body) {
    const std::string payload = std::string(1, static_cast<char>(flags)) + body;
    std::string frame(1, '\x82');  // FIN, binary
    const size_t n = payload.size();
    if (n < 126) {
      frame += static_cast<char>(0x80 | n);
    } else {
      frame += static_cast<char>(0x80 | 126);
      frame += static_cast<char>((n >> 8) & 0xff);
      frame += static_cast<char>(n & 0xff);
    }
    const char mask[4] = {0x12, 0x34, 0x56, 0x78};
    frame.append(mask, 4);
    for (size_t i = 0; i < n; ++i) frame += static_cast<char>(payload[i] ^ mask[i % 4]);
    WriteAll(frame);
  }

  // One ZMTP frame: its flags and body.
  bool Receive(uint8_t* flags, std::string* body) {
    unsigned char head[2];
    if (!ReadAll(head, 2)) return false;
    uint64_t n = head[1] & 0x7f;
    if (n == 126) {
      unsigned char ext[2];
      if (!ReadAll(ext, 2)) return false;
      n = (uint64_t{ext[0]} << 8) | ext[1];
    } else if (n == 127) {
      unsigned char ext[8];
      if (!ReadAll(ext, 8)) return false;
      n = 0;
      for (unsigned char b : ext) n = (n << 8) | b;
    }
    std::string payload(n, '\0');
    if (n > 0 && !ReadAll(payload.data(), n)) return false;
    if ((head[0] & 0x0f) != 0x02 || payload.empty()) return Receive(flags, body);  // skip
    *flags = static_cast<uint8_t>(payload[0]);
    *body = payload.substr(1);
    return true;
  }

 private:
  void WriteAll(const std::string& s) {
    size_t done = 0;
    while (done < s.size()) {
      const ssize_t w = write(fd_, s.data() + done, s.size() - done);
      if (w <= 0) throw std::runtime_error("write failed");
      done += static_cast<size_t>(w);
    }
  }
  bool ReadAll(void* out, size_t n) {
    size_t done = 0;
    while (done < n) {
      const ssize_t r = read(fd_, static_cast<char*>(out) + done, n - done);
      if (r <= 0) return false;
      done += static_cast<size_t>(r);
    }
    return true;
  }
  int fd_ = -1;
};

}  // namespace insp::test
