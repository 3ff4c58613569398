#include "insp/mpc/solver_pool.h"

#include <malloc.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/syscall.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <mutex>
#include <stdexcept>
#include <string>
#include <type_traits>

#include "solver_pool_internal.h"

extern char** environ;

namespace {
// Set in a solver host: getrusage() answers zeros there (see below).
std::atomic<bool> quiet_rusage{false};
}  // namespace

// Ipopt 3.11.9 reads getrusage() (its CpuTime and SysTime) at the start and end of every
// timed task, dozens of times per iteration, for timing statistics this program never prints
// and for max_cpu_time, which it does not use (a solve's budget is wall-clock time, checked in
// the intermediate callback). This definition, in the executable, is the one the dynamic
// linker binds Ipopt's calls to: in a solver host it answers zeros without a system call
// (those calls were about 9 % of a host's CPU time, profiled under 16 missions); everywhere
// else it is the system call. With the heap kept below: a host's CPU time per Step 25-30 %
// lower under 16 missions (insp-bench-service, measured with and without).
extern "C" int getrusage(int who, struct rusage* usage) noexcept {
  if (quiet_rusage.load(std::memory_order_relaxed)) {
    std::memset(usage, 0, sizeof *usage);
    return 0;
  }
  return static_cast<int>(::syscall(SYS_getrusage, who, usage));
}

namespace insp::mpc {
namespace {

using Clock = std::chrono::steady_clock;

// The hosts are this program: the same layout on both ends of the pipe. Every field of the
// options goes over field by field; these catch a field added without its line below.
static_assert(sizeof(MpcParameters) == 26 * sizeof(double),
              "MpcParameters changed: update PutParams/GetParams");
static_assert(sizeof(MpcOptions) == sizeof(MpcParameters) + 136,
              "MpcOptions changed: update PutOptions/GetOptions");

constexpr double kMinBudgetS = 0.005;   // the least a solve gets after waiting for its host
constexpr double kHostTimeoutS = 30.0;  // a host silent this long is hung: killed, restarted

// Requests and replies: a 4-byte length, then the body written by Writer.
enum class Op : uint8_t { kMesh = 1, kCreate = 2, kSolve = 3, kDrop = 4 };
enum class Status : uint8_t { kOk = 0, kError = 1, kNeedMesh = 2 };

class Writer {
 public:
  template <typename T>
  void Put(T v) {
    static_assert(std::is_trivially_copyable_v<T>);
    bytes.append(reinterpret_cast<const char*>(&v), sizeof v);
  }
  void Put(const Eigen::Vector3d& v) {
    for (int i = 0; i < 3; ++i) Put(v[i]);
  }
  void Put(const std::string& s) {
    Put(static_cast<uint32_t>(s.size()));
    bytes += s;
  }
  std::string bytes;
};

class Reader {
 public:
  explicit Reader(const std::string& b) : b_(b) {}
  template <typename T>
  T Get() {
    static_assert(std::is_trivially_copyable_v<T>);
    if (at_ + sizeof(T) > b_.size()) throw std::runtime_error("solver host: message too short");
    T v;
    std::memcpy(&v, b_.data() + at_, sizeof v);
    at_ += sizeof v;
    return v;
  }
  Eigen::Vector3d Vec() {
    Eigen::Vector3d v;
    for (int i = 0; i < 3; ++i) v[i] = Get<double>();
    return v;
  }
  std::string String() {
    const auto n = Get<uint32_t>();
    if (at_ + n > b_.size()) throw std::runtime_error("solver host: message too short");
    std::string s = b_.substr(at_, n);
    at_ += n;
    return s;
  }
  size_t Count(size_t element_bytes) {  // a count that fits in what is left
    const auto n = Get<uint32_t>();
    if (n * element_bytes > b_.size() - at_) throw std::runtime_error("solver host: bad count");
    return n;
  }

 private:
  const std::string& b_;
  size_t at_ = 0;
};

void PutParams(Writer& w, const MpcParameters& p) {
  for (double v : {p.h,
                   p.mass,
                   p.gravity,
                   p.max_thrust,
                   p.max_tilt,
                   p.max_climb,
                   p.max_descent,
                   p.max_speed,
                   p.drone_radius,
                   p.activation,
                   p.d_min,
                   p.d_max,
                   p.d_opt,
                   p.max_incidence,
                   p.sigmoid_level,
                   p.occlusion_width,
                   p.w_height,
                   p.w_incidence,
                   p.w_occlusion,
                   p.w_information,
                   p.w_obstacle,
                   p.w_mesh,
                   p.q})
    w.Put(v);
  w.Put(p.r_diag);
}

MpcParameters GetParams(Reader& r) {
  MpcParameters p;
  for (double* v : {&p.h,
                    &p.mass,
                    &p.gravity,
                    &p.max_thrust,
                    &p.max_tilt,
                    &p.max_climb,
                    &p.max_descent,
                    &p.max_speed,
                    &p.drone_radius,
                    &p.activation,
                    &p.d_min,
                    &p.d_max,
                    &p.d_opt,
                    &p.max_incidence,
                    &p.sigmoid_level,
                    &p.occlusion_width,
                    &p.w_height,
                    &p.w_incidence,
                    &p.w_occlusion,
                    &p.w_information,
                    &p.w_obstacle,
                    &p.w_mesh,
                    &p.q})
    *v = r.Get<double>();
  p.r_diag = r.Vec();
  return p;
}

void PutOptions(Writer& w, const MpcOptions& o) {
  PutParams(w, o.params);
  w.Put(o.horizon);
  w.Put(o.max_iterations);
  w.Put(o.information_all_stages);
  w.Put(o.exclude_lock_wait);
  for (double v : {o.time_budget_s, o.cold_time_budget_s, o.tolerance, o.velocity_weight,
                   o.acceptable_tolerance, o.acceptable_violation, o.mesh_margin_m, o.yaw})
    w.Put(v);
  w.Put(o.workspace.min);
  w.Put(o.workspace.max);
}

MpcOptions GetOptions(Reader& r) {
  MpcOptions o;
  o.params = GetParams(r);
  o.horizon = r.Get<int>();
  o.max_iterations = r.Get<int>();
  o.information_all_stages = r.Get<bool>();
  o.exclude_lock_wait = r.Get<bool>();
  for (double* v : {&o.time_budget_s, &o.cold_time_budget_s, &o.tolerance, &o.velocity_weight,
                    &o.acceptable_tolerance, &o.acceptable_violation, &o.mesh_margin_m, &o.yaw})
    *v = r.Get<double>();
  o.workspace.min = r.Vec();
  o.workspace.max = r.Vec();
  return o;
}

void PutObstacles(Writer& w, const std::vector<geometry::Ellipsoid>& obstacles) {
  w.Put(static_cast<uint32_t>(obstacles.size()));
  for (const geometry::Ellipsoid& e : obstacles) {
    w.Put(e.centre);
    w.Put(e.radii);
    for (int i = 0; i < 9; ++i) w.Put(e.rotation.data()[i]);
  }
}

void PutMovers(Writer& w, const std::vector<MovingSphere>& movers) {
  w.Put(static_cast<uint32_t>(movers.size()));
  for (const MovingSphere& m : movers) {
    w.Put(m.radius);
    w.Put(static_cast<uint32_t>(m.centres.size()));
    for (const Eigen::Vector3d& c : m.centres) w.Put(c);
  }
}

std::vector<MovingSphere> GetMovers(Reader& r) {
  std::vector<MovingSphere> movers(r.Count(sizeof(double) + sizeof(uint32_t)));
  for (MovingSphere& m : movers) {
    m.radius = r.Get<double>();
    m.centres.resize(r.Count(3 * sizeof(double)));
    for (Eigen::Vector3d& c : m.centres) c = r.Vec();
  }
  return movers;
}

std::vector<geometry::Ellipsoid> GetObstacles(Reader& r) {
  std::vector<geometry::Ellipsoid> out(r.Count(15 * sizeof(double)));
  for (geometry::Ellipsoid& e : out) {
    e.centre = r.Vec();
    e.radii = r.Vec();
    for (int i = 0; i < 9; ++i) e.rotation.data()[i] = r.Get<double>();
  }
  return out;
}

// ---- the host side ----

bool ReadAll(int fd, void* data, size_t n) {
  auto* p = static_cast<char*>(data);
  while (n > 0) {
    const ssize_t got = ::read(fd, p, n);
    if (got <= 0) {
      if (got < 0 && errno == EINTR) continue;
      return false;
    }
    p += got;
    n -= static_cast<size_t>(got);
  }
  return true;
}

bool WriteAll(int fd, const void* data, size_t n) {
  const auto* p = static_cast<const char*>(data);
  while (n > 0) {
    const ssize_t put = ::send(fd, p, n, MSG_NOSIGNAL);
    if (put <= 0) {
      if (put < 0 && errno == EINTR) continue;
      return false;
    }
    p += put;
    n -= static_cast<size_t>(put);
  }
  return true;
}

bool ReadMessage(int fd, std::string* out) {
  uint32_t n = 0;
  if (!ReadAll(fd, &n, sizeof n)) return false;
  out->resize(n);
  return ReadAll(fd, out->data(), n);
}

// The server's side: false also when the host has not answered within `timeout_s` (hung or
// stopped: it is killed and started again).
bool ReadReply(int fd, std::string* out, double timeout_s) {
  pollfd p{fd, POLLIN, 0};
  const int ms = static_cast<int>(1e3 * timeout_s);
  int rc;
  do {
    rc = ::poll(&p, 1, ms);
  } while (rc < 0 && errno == EINTR);
  return rc > 0 && ReadMessage(fd, out);
}

bool WriteMessage(int fd, const std::string& body) {
  const auto n = static_cast<uint32_t>(body.size());
  return WriteAll(fd, &n, sizeof n) && WriteAll(fd, body.data(), body.size());
}

struct HostMesh {
  std::shared_ptr<const geometry::MeshIndex> index;
  int users = 0;
};

struct HostController {
  std::unique_ptr<MpcController> controller;
  uint64_t mesh = 0;  // 0: none
};

// One request on the host; the reply's body.
std::string Serve(const std::string& request, std::map<uint64_t, HostMesh>* meshes,
                  std::map<uint64_t, HostController>* controllers) {
  Reader r(request);
  Writer w;
  const auto op = static_cast<Op>(r.Get<uint8_t>());
  const auto id = r.Get<uint64_t>();
  switch (op) {
    case Op::kMesh: {
      std::vector<geometry::Vec3> vertices(r.Count(3 * sizeof(double)));
      for (geometry::Vec3& v : vertices) v = r.Vec();
      std::vector<geometry::Face> faces(r.Count(3 * sizeof(int)));
      for (geometry::Face& f : faces)
        for (int& i : f) i = r.Get<int>();
      auto mesh =
          std::make_shared<const geometry::TriangleMesh>(std::move(vertices), std::move(faces));
      (*meshes)[id].index = std::make_shared<const geometry::MeshIndex>(mesh);
      w.Put(Status::kOk);
      return w.bytes;
    }
    case Op::kCreate: {
      const auto mesh_id = r.Get<uint64_t>();
      const MpcOptions options = GetOptions(r);
      std::vector<geometry::Ellipsoid> obstacles = GetObstacles(r);
      std::shared_ptr<const geometry::MeshIndex> index;
      if (mesh_id != 0) {
        const auto it = meshes->find(mesh_id);
        if (it == meshes->end()) {
          w.Put(Status::kNeedMesh);
          return w.bytes;
        }
        index = it->second.index;
      }
      auto controller = std::make_unique<MpcController>(options, index, std::move(obstacles));
      if (mesh_id != 0) ++(*meshes)[mesh_id].users;  // only once the controller exists
      HostController& c = (*controllers)[id];
      c.mesh = mesh_id;
      c.controller = std::move(controller);
      w.Put(Status::kOk);
      return w.bytes;
    }
    case Op::kSolve: {
      const auto it = controllers->find(id);
      if (it == controllers->end()) throw std::runtime_error("no controller " + std::to_string(id));
      MpcController& c = *it->second.controller;
      c.LimitNextBudget(r.Get<double>());
      State x;
      for (int i = 0; i < 6; ++i) x[i] = r.Get<double>();
      if (r.Get<bool>()) {
        c.SetTarget(r.Vec());
      } else {
        c.SetTarget(std::nullopt);
      }
      if (r.Get<bool>()) c.SetObstacles(GetObstacles(r));
      if (r.Get<bool>()) c.SetMovingSpheres(GetMovers(r));
      switch (r.Get<uint8_t>()) {  // 0 unchanged, 1 none, 2 this one
        case 1:
          c.SetInformation(nullptr);
          break;
        case 2: {
          const MpcParameters params = GetParams(r);
          std::vector<geometry::Triangle> tris(r.Count(13 * sizeof(double)));
          for (geometry::Triangle& t : tris) {
            t.a = r.Vec(), t.b = r.Vec(), t.c = r.Vec(), t.normal = r.Vec(), t.centroid = r.Vec();
            t.area = r.Get<double>();
          }
          const std::vector<geometry::Ellipsoid> obstacles = GetObstacles(r);
          c.SetInformation(std::make_shared<const InformationCost>(tris, obstacles, params));
          break;
        }
        default:
          break;
      }
      MpcSummary s;
      const Input u = c.Solve(x, &s);
      w.Put(Status::kOk);
      for (int i = 0; i < 3; ++i) w.Put(u[i]);
      w.Put(static_cast<int>(s.status));
      w.Put(s.iterations);
      w.Put(s.solve_time_s);
      w.Put(s.cost);
      w.Put(s.constraint_violation);
      w.Put(s.fallback);
      w.Put(s.message);
      w.Put(static_cast<uint32_t>(c.predicted_states().size()));
      for (const State& p : c.predicted_states())
        for (int i = 0; i < 6; ++i) w.Put(p[i]);
      return w.bytes;
    }
    case Op::kDrop: {
      const auto it = controllers->find(id);
      if (it != controllers->end()) {
        const uint64_t mesh_id = it->second.mesh;
        controllers->erase(it);
        const auto m = meshes->find(mesh_id);
        if (m != meshes->end() && --m->second.users <= 0) meshes->erase(m);
      }
      w.Put(Status::kOk);
      return w.bytes;
    }
  }
  throw std::runtime_error("unknown request " + std::to_string(static_cast<int>(op)));
}

// ---- the pool, in the server ----

class HostLost : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct Host {
  std::mutex mutex;  // one request at a time
  pid_t pid = -1;
  int fd = -1;
  uint64_t generation = 0;
  int controllers = 0;
  bool retired = false;  // the pool stopped: not started again
};

class Pool {
 public:
  static Pool& Get() {
    static Pool pool;
    return pool;
  }

  void Start(int n) {
    Stop();
    std::lock_guard<std::mutex> lock(mutex_);
    hosts_.clear();
    for (int i = 0; i < n; ++i) {
      hosts_.push_back(std::make_shared<Host>());
      Spawn(*hosts_.back());
    }
  }

  // (A host's mutex is never taken with the pool's held: Solve takes them the other way.)
  void Stop() {
    std::vector<std::shared_ptr<Host>> hosts;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      hosts.swap(hosts_);
    }
    for (auto& h : hosts) {
      std::lock_guard<std::mutex> host_lock(h->mutex);
      h->retired = true;
      Close(*h);
    }
  }

  int size() {
    std::lock_guard<std::mutex> lock(mutex_);
    return static_cast<int>(hosts_.size());
  }

  std::vector<int> pids() {
    std::vector<std::shared_ptr<Host>> hosts;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      hosts = hosts_;
    }
    std::vector<int> out;
    for (auto& h : hosts) {
      std::lock_guard<std::mutex> host_lock(h->mutex);
      out.push_back(h->pid);
    }
    return out;
  }

  // The host with the fewest controllers (counted), and a new controller id.
  int Assign(uint64_t* id) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (hosts_.empty()) return -1;
    int best = 0;
    for (size_t i = 1; i < hosts_.size(); ++i)
      if (hosts_[i]->controllers < hosts_[static_cast<size_t>(best)]->controllers)
        best = static_cast<int>(i);
    ++hosts_[static_cast<size_t>(best)]->controllers;
    *id = ++next_id_;
    return best;
  }

  void Release(int host) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (host >= 0 && host < static_cast<int>(hosts_.size()))
      --hosts_[static_cast<size_t>(host)]->controllers;
  }

  // A stable id for a mesh (0 for none).
  uint64_t MeshId(const std::shared_ptr<const geometry::MeshIndex>& mesh) {
    if (!mesh) return 0;
    std::lock_guard<std::mutex> lock(mutex_);
    for (auto it = meshes_.begin(); it != meshes_.end();)
      it = it->second.first.expired() ? meshes_.erase(it) : std::next(it);
    auto& entry = meshes_[mesh.get()];
    if (entry.first.lock() != mesh) entry = {mesh, ++next_id_};
    return entry.second;
  }

  // Sends a request to a host, returns the reply; HostLost (and the host started again, a
  // new generation) when it did not answer. `generation` is the host's, after.
  template <typename F>
  auto With(int host, F&& f) {
    std::shared_ptr<Host> h;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (host < 0 || host >= static_cast<int>(hosts_.size()))
        throw HostLost("solver hosts stopped");
      h = hosts_[static_cast<size_t>(host)];
    }
    std::lock_guard<std::mutex> lock(h->mutex);
    Revive(*h);
    return f(*h);
  }

  std::string Call(Host& h, const std::string& request) {
    std::string reply;
    if (h.fd >= 0 && WriteMessage(h.fd, request) && ReadReply(h.fd, &reply, kHostTimeoutS))
      return reply;
    // The host died, hung or its pipe broke: start it again; what it held is gone.
    const pid_t pid = h.pid;
    if (pid > 0) ::kill(pid, SIGKILL);  // (a dead one: no effect)
    int status = 0;
    Close(h, &status);
    std::string why = "solver host " + std::to_string(pid);
    if (WIFSIGNALED(status)) {
      why += " died of signal " + std::to_string(WTERMSIG(status));
    } else {
      why += " exited (" + std::to_string(WEXITSTATUS(status)) + ")";
    }
    try {
      Spawn(h);
    } catch (const std::exception& e) {  // tried again on the next request
      why += std::string("; ") + e.what();
    }
    throw HostLost(why);
  }

  // A host whose restart failed is tried again (under its mutex).
  void Revive(Host& h) {
    if (h.fd >= 0) return;
    if (h.retired) throw HostLost("solver hosts stopped");
    try {
      Spawn(h);
    } catch (const std::exception& e) {
      throw HostLost(e.what());
    }
  }

 private:
  void Spawn(Host& h) {
    int fds[2];
    if (socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, fds) != 0)
      throw std::runtime_error(std::string("solver host: socketpair: ") + std::strerror(errno));
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_adddup2(&actions, fds[1], 3);  // dup2 clears close-on-exec
    char exe[] = "/proc/self/exe", flag[] = "--solver-host", fd[] = "3";
    char* argv[] = {exe, flag, fd, nullptr};
    const int rc = posix_spawn(&h.pid, exe, &actions, nullptr, argv, environ);
    posix_spawn_file_actions_destroy(&actions);
    ::close(fds[1]);
    if (rc != 0) {
      ::close(fds[0]);
      h.pid = -1;
      throw std::runtime_error(std::string("solver host: cannot start: ") + std::strerror(rc));
    }
    h.fd = fds[0];
    static std::atomic<uint64_t> generations{0};  // over every host ever started
    h.generation = ++generations;
  }

  static void Close(Host& h, int* status = nullptr) {
    if (h.fd >= 0) ::close(h.fd);  // the host sees the end of its pipe and exits
    h.fd = -1;
    if (h.pid > 0) {
      int s = 0;
      ::waitpid(h.pid, &s, 0);
      if (status) *status = s;
    }
    h.pid = -1;
  }

  std::mutex mutex_;
  std::vector<std::shared_ptr<Host>> hosts_;
  std::map<const geometry::MeshIndex*,
           std::pair<std::weak_ptr<const geometry::MeshIndex>, uint64_t>>
      meshes_;
  uint64_t next_id_ = 0;
};

}  // namespace

bool RunSolverHostIfAsked(int argc, char** argv) {
  if (argc != 3 || std::string(argv[1]) != "--solver-host") return false;
  const int fd = std::atoi(argv[2]);
  // The server going away, even by kill -9, closes its end of the pipe: the read below ends
  // (PR_SET_PDEATHSIG would not do: it fires when the spawning *thread* ends, and a host that
  // died is started again from whichever thread found out).
  ::signal(SIGINT, SIG_IGN);  // Ctrl-C is for the server; it closes our pipe
  ::signal(SIGTERM, SIG_IGN);
  quiet_rusage = true;
  // Every solve allocates and frees the same few MB (Ipopt's vectors, MUMPS' work arrays):
  // keep them in the heap instead of giving them back to the system after each solve and
  // faulting them in again in the next (brk, munmap and page faults were ~10 % of a host's
  // CPU time). A host's heap stays at its high-water mark, tens of MB. (Setting these turns
  // glibc's dynamic mmap threshold off, so it is set too: 32 MiB is glibc's largest.)
  if (::mallopt(M_MMAP_THRESHOLD, 32 << 20) != 1 || ::mallopt(M_TRIM_THRESHOLD, 256 << 20) != 1 ||
      ::mallopt(M_TOP_PAD, 16 << 20) != 1)
    std::fprintf(stderr, "inspectord solver host: mallopt refused a setting\n");
  std::map<uint64_t, HostMesh> meshes;
  std::map<uint64_t, HostController> controllers;
  std::string request;
  while (ReadMessage(fd, &request)) {
    std::string reply;
    try {
      reply = Serve(request, &meshes, &controllers);
    } catch (const std::exception& e) {
      Writer w;
      w.Put(Status::kError);
      w.Put(std::string(e.what()));
      reply = w.bytes;
    }
    if (!WriteMessage(fd, reply)) break;
  }
  return true;
}

void StartSolverHosts(int hosts) {
  if (hosts < 0) throw std::invalid_argument("solver hosts must be >= 0");
  if (hosts == 0) {
    Pool::Get().Stop();
    return;
  }
  Pool::Get().Start(hosts);
}

void StopSolverHosts() { Pool::Get().Stop(); }
int SolverHosts() { return Pool::Get().size(); }
std::vector<int> SolverHostPids() { return Pool::Get().pids(); }

namespace internal {
namespace {

// A reply's status; throws the host's error.
void Check(Reader& r) {
  const auto s = static_cast<Status>(r.Get<uint8_t>());
  if (s == Status::kError) throw std::runtime_error("solver host: " + r.String());
}

}  // namespace

std::unique_ptr<RemoteController> RemoteController::CreateIfHosted(
    const MpcOptions& options, std::shared_ptr<const geometry::MeshIndex> mesh,
    const std::vector<geometry::Ellipsoid>& obstacles) {
  uint64_t id = 0;
  const int host = Pool::Get().Assign(&id);
  if (host < 0) return nullptr;
  std::unique_ptr<RemoteController> c(new RemoteController);
  c->options_ = options;
  c->mesh_ = std::move(mesh);
  c->obstacles_ = obstacles;
  c->host_ = host;
  c->id_ = id;
  return c;
}

RemoteController::~RemoteController() {
  try {
    if (generation_ != 0) {
      Pool::Get().With(host_, [&](Host& h) {
        if (h.generation != generation_) return;  // that host is gone, and the problem with it
        Writer w;
        w.Put(Op::kDrop);
        w.Put(id_);
        Pool::Get().Call(h, w.bytes);
      });
    }
  } catch (const std::exception&) {  // nothing to drop in a host that went away
  }
  Pool::Get().Release(host_);
}

void RemoteController::SetInformation(std::shared_ptr<const InformationCost> information) {
  information_changed_ = information_changed_ || information != information_;
  information_ = std::move(information);
}

void RemoteController::SetMovingSpheres(std::vector<MovingSphere> spheres) {
  movers_ = std::move(spheres);
  movers_changed_ = true;
}

void RemoteController::SetObstacles(std::vector<geometry::Ellipsoid> obstacles) {
  for (const geometry::Ellipsoid& e : obstacles) e.Validate();
  obstacles_ = std::move(obstacles);
  obstacles_changed_ = true;
}

Input RemoteController::Solve(const State& x, MpcSummary* summary, std::vector<State>* predicted) {
  const auto start = Clock::now();
  Pool& pool = Pool::Get();
  try {
    return pool.With(host_, [&](Host& h) {
      if (h.generation != generation_) {  // (re)build the problem in this host
        const uint64_t mesh_id = pool.MeshId(mesh_);
        Writer create;
        create.Put(Op::kCreate);
        create.Put(id_);
        create.Put(mesh_id);
        PutOptions(create, options_);
        PutObstacles(create, obstacles_);
        std::string reply = pool.Call(h, create.bytes);
        if (static_cast<Status>(reply.at(0)) == Status::kNeedMesh) {
          Writer m;
          m.Put(Op::kMesh);
          m.Put(mesh_id);
          const geometry::TriangleMesh& mesh = mesh_->mesh();
          m.Put(static_cast<uint32_t>(mesh.vertices().size()));
          for (const geometry::Vec3& v : mesh.vertices()) m.Put(v);
          m.Put(static_cast<uint32_t>(mesh.faces().size()));
          for (const geometry::Face& f : mesh.faces())
            for (int i : f) m.Put(i);
          std::string sent = pool.Call(h, m.bytes);
          Reader mr(sent);
          Check(mr);
          reply = pool.Call(h, create.bytes);
        }
        Reader cr(reply);
        Check(cr);
        generation_ = h.generation;
        obstacles_changed_ = false;
        information_changed_ = true;         // the new problem has none yet
        movers_changed_ = !movers_.empty();  // nor moving spheres
      }
      // The period's budget counts from when the step asked, not from when the host was free
      // (a command late by another mission's long solve is no use either); a floor of a few
      // Ipopt iterations.
      const double waited = std::chrono::duration<double>(Clock::now() - start).count();
      const double budget = std::max(kMinBudgetS, options_.time_budget_s - waited);
      Writer w;
      w.Put(Op::kSolve);
      w.Put(id_);
      w.Put(budget);
      for (int i = 0; i < 6; ++i) w.Put(x[i]);
      w.Put(target_.has_value());
      if (target_) w.Put(*target_);
      w.Put(obstacles_changed_);
      if (obstacles_changed_) PutObstacles(w, obstacles_);
      w.Put(movers_changed_);
      if (movers_changed_) PutMovers(w, movers_);
      if (!information_changed_) {
        w.Put(uint8_t{0});
      } else if (!information_) {
        w.Put(uint8_t{1});
      } else {
        w.Put(uint8_t{2});
        PutParams(w, information_->params());
        w.Put(static_cast<uint32_t>(information_->triangles().size()));
        for (const geometry::Triangle& t : information_->triangles()) {
          w.Put(t.a), w.Put(t.b), w.Put(t.c), w.Put(t.normal), w.Put(t.centroid);
          w.Put(t.area);
        }
        PutObstacles(w, information_->source_obstacles());
      }
      const std::string reply = pool.Call(h, w.bytes);
      Reader r(reply);
      Check(r);
      obstacles_changed_ = information_changed_ = movers_changed_ = false;
      Input u;
      for (int i = 0; i < 3; ++i) u[i] = r.Get<double>();
      MpcSummary s;
      s.status = static_cast<SolveStatus>(r.Get<int>());
      s.iterations = r.Get<int>();
      r.Get<double>();  // the host's solve time; ours below includes the wait for the host
      s.cost = r.Get<double>();
      s.constraint_violation = r.Get<double>();
      s.fallback = r.Get<bool>();
      s.message = r.String();
      predicted->resize(r.Count(6 * sizeof(double)));
      for (State& p : *predicted)
        for (int i = 0; i < 6; ++i) p[i] = r.Get<double>();
      s.solve_time_s = std::chrono::duration<double>(Clock::now() - start).count();
      if (summary) *summary = s;
      return u;
    });
  } catch (const HostLost& e) {
    generation_ = 0;  // rebuilt on the next solve
    MpcSummary s;
    s.status = SolveStatus::kFailed;
    s.fallback = true;
    s.message = std::string(e.what()) + ": braking";
    s.solve_time_s = std::chrono::duration<double>(Clock::now() - start).count();
    if (summary) *summary = s;
    const MpcParameters& p = options_.params;
    const std::vector<Input> brake = BrakingInputs(x, options_.horizon, options_.yaw, p.h, p.mass,
                                                   p.gravity, p.max_thrust, p.max_tilt);
    predicted->assign(1, x);  // the braking it flies until a host is back
    for (const Input& u : brake)
      predicted->push_back(Step(predicted->back(), u, options_.yaw, p.h, p.mass, p.gravity));
    return brake.front();
  }
}

}  // namespace internal
}  // namespace insp::mpc
