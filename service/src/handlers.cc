#include "handlers.h"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <random>

#include "insp/geometry/mesh_io.h"
#include "insp/geometry/scenes.h"
#include "insp/planner/export.h"
#include "insp/planner/planner.h"
#include "insp/v1/health.pb.h"
#include "insp/v1/mission.pb.h"
#include "insp/v1/planner.pb.h"
#include "insp/v1/world.pb.h"

namespace insp::service {
namespace {

constexpr size_t kRepliesPerSession = 32;

geometry::Vec3 FromProto(const v1::Vec3& v, const std::string& what) {
  const geometry::Vec3 out(v.x(), v.y(), v.z());
  if (!out.allFinite()) throw RpcError(v1::INVALID_ARGUMENT, what + " is not finite");
  return out;
}

void ToProto(const geometry::Vec3& v, v1::Vec3* out) {
  out->set_x(v.x());
  out->set_y(v.y());
  out->set_z(v.z());
}

geometry::Ellipsoid FromProto(const v1::Ellipsoid& e, int index) {
  const std::string name = "obstacle " + std::to_string(index);
  geometry::Ellipsoid out;
  out.centre = FromProto(e.centre(), name + " centre");
  out.radii = FromProto(e.radii(), name + " radii");
  const geometry::Vec3 rpy = FromProto(e.rpy(), name + " rpy");
  out.rotation = geometry::RotationFromRollPitchYaw(rpy.x(), rpy.y(), rpy.z());
  try {
    out.Validate();
  } catch (const std::invalid_argument& err) {
    throw RpcError(v1::INVALID_ARGUMENT, name + ": " + err.what());
  }
  return out;
}

void Describe(const LoadedWorld& w, v1::WorldInfo* info) {
  const geometry::World& world = *w.world;
  info->set_name(world.name);
  info->set_world_id(w.id);
  info->set_triangles(world.mesh->num_triangles());
  info->set_surface_area_m2(world.mesh->surface_area());
  info->set_closed(world.mesh_report.closed);
  ToProto(world.workspace.min, info->mutable_workspace_min());
  ToProto(world.workspace.max, info->mutable_workspace_max());
  info->set_known_obstacles(static_cast<int>(world.obstacles.size()));
  for (const std::string& warning : world.mesh_report.warnings) info->add_warnings(warning);
}

std::string NewToken() {
  static std::mutex m;
  static std::mt19937_64 rng(std::random_device{}());
  std::lock_guard<std::mutex> lock(m);
  char buffer[33];
  std::snprintf(buffer, sizeof buffer, "%016llx%016llx", static_cast<unsigned long long>(rng()),
                static_cast<unsigned long long>(rng()));
  return buffer;
}

// Runs f, turning the library's exceptions into status codes.
template <typename F>
void Guard(F&& f) {
  try {
    f();
  } catch (const RpcError&) {
    throw;
  } catch (const geometry::MeshLoadError& e) {
    throw RpcError(v1::INVALID_ARGUMENT, e.what());
  } catch (const std::invalid_argument& e) {
    throw RpcError(v1::INVALID_ARGUMENT, e.what());
  } catch (const std::logic_error& e) {
    throw RpcError(v1::FAILED_PRECONDITION, e.what());
  }
}

}  // namespace

ServiceState::ServiceState(const ServerConfig& config) : config_(config) {
  if (!config.scene.empty()) LoadScene(config.scene, false);
}

std::shared_ptr<const LoadedWorld> ServiceState::CurrentWorld() const {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!world_)
    throw RpcError(v1::FAILED_PRECONDITION, "no world loaded: call World/LoadScene or LoadMesh");
  return world_;
}

void ServiceState::Install(std::shared_ptr<const geometry::World> world) {
  auto loaded = std::make_shared<LoadedWorld>();
  loaded->world = std::move(world);
  std::lock_guard<std::mutex> lock(mutex_);
  loaded->id = next_world_id_++;
  world_ = std::move(loaded);
}

void ServiceState::LoadScene(const std::string& scene, bool obstacles_known) {
  auto world = std::make_shared<geometry::World>(geometry::LoadWorld(scene));
  if (!obstacles_known) world->obstacles.clear();
  Install(std::move(world));
}

std::shared_ptr<Session> ServiceState::SessionIfAny(const std::string& token) {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto it = sessions_.find(token);
  return it == sessions_.end() ? nullptr : it->second;
}

std::shared_ptr<Session> ServiceState::FindSession(const std::string& token) {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto it = sessions_.find(token);
  if (token.empty() || it == sessions_.end())
    throw RpcError(v1::NOT_FOUND, "session '" + token + "' not found (unknown or expired)");
  it->second->last_used = Clock::now();
  return it->second;
}

int ServiceState::sessions() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return static_cast<int>(sessions_.size());
}

void ServiceState::ExpireSessions() {
  const auto now = Clock::now();
  std::lock_guard<std::mutex> lock(mutex_);
  for (auto it = sessions_.begin(); it != sessions_.end();) {
    const double idle = std::chrono::duration<double>(now - it->second->last_used).count();
    it = idle > config_.session_idle_s ? sessions_.erase(it) : std::next(it);
  }
}

bool ServiceState::CachedReply(const std::string& session, const std::string& request_id,
                               std::string* reply) {
  const std::shared_ptr<Session> s = request_id.empty() ? nullptr : SessionIfAny(session);
  if (!s) return false;
  std::lock_guard<std::mutex> lock(s->mutex);
  for (const auto& [id, r] : s->replies) {
    if (id == request_id) {
      *reply = r;
      return true;
    }
  }
  return false;
}

void ServiceState::CacheReply(const std::string& session, const std::string& request_id,
                              const std::string& reply) {
  const std::shared_ptr<Session> s = request_id.empty() ? nullptr : SessionIfAny(session);
  if (!s) return;
  std::lock_guard<std::mutex> lock(s->mutex);
  s->replies.emplace_back(request_id, reply);
  if (s->replies.size() > kRepliesPerSession) s->replies.pop_front();
}

std::shared_ptr<const planner::Plan> ServiceState::PlanFor(
    const std::shared_ptr<const LoadedWorld>& w, uint64_t plan_id) {
  if (plan_id != 0) {
    std::lock_guard<std::mutex> lock(mutex_);
    const auto it = plans_.find(plan_id);
    if (it == plans_.end())
      throw RpcError(v1::NOT_FOUND, "plan " + std::to_string(plan_id) + " not found");
    if (it->second.first != w->id)
      throw RpcError(v1::FAILED_PRECONDITION,
                     "plan " + std::to_string(plan_id) + " is for another world");
    return it->second.second;
  }
  std::lock_guard<std::mutex> plan_lock(plan_mutex_);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (world_ && world_->id == w->id && world_->plan) return world_->plan;
  }
  auto plan = std::make_shared<const planner::Plan>(
      planner::PlanInspection(*w->world, planner::PlannerOptions{}));
  std::lock_guard<std::mutex> lock(mutex_);
  if (world_ && world_->id == w->id) {  // keep it with the world for the next sessions
    auto updated = std::make_shared<LoadedWorld>(*world_);
    updated->plan = plan;
    world_ = updated;
  }
  return plan;
}

void ServiceState::Register(Dispatcher* d) {
  d->Register<v1::HealthCheckRequest, v1::HealthCheckReply>(
      "/insp.v1.Health/Check", [this](const auto&, auto* reply, CallContext&) {
        reply->set_status(v1::HealthCheckReply::SERVING);
        reply->set_api_version(1);
        reply->set_sessions(sessions());
        reply->set_uptime_s(std::chrono::duration<double>(Clock::now() - started_).count());
      });

  d->Register<v1::LoadSceneRequest, v1::WorldInfo>(
      "/insp.v1.World/LoadScene", [this](const auto& req, auto* reply, CallContext&) {
        if (!geometry::IsBuiltinScene(req.scene()))
          throw RpcError(v1::NOT_FOUND, "no built-in scene '" + req.scene() + "'");
        Guard([&] { LoadScene(req.scene(), req.obstacles_known()); });
        Describe(*CurrentWorld(), reply);
      });
  d->Register<v1::LoadMeshRequest, v1::WorldInfo>(
      "/insp.v1.World/LoadMesh", [this](const auto& req, auto* reply, CallContext&) {
        geometry::WorldOptions o;
        std::vector<geometry::Ellipsoid> obstacles;
        for (int i = 0; i < req.obstacles_size(); ++i)
          obstacles.push_back(FromProto(req.obstacles(i), i));
        Guard([&] {
          if (!req.units().empty()) o.load.unit_scale = geometry::ParseUnitScale(req.units());
          if (!req.up_axis().empty()) o.load.up_axis = geometry::ParseUpAxis(req.up_axis());
          std::string path = req.path();
          // Sent bytes go to a temporary file with the format's extension (the loader picks
          // the importer by it), removed however the load ends.
          struct Remove {
            std::string file;
            ~Remove() {
              if (!file.empty()) std::remove(file.c_str());
            }
          } temp;
          if (req.has_data()) {
            const std::string ext = req.format().empty() ? "stl" : req.format();
            if (ext.find_first_not_of("abcdefghijklmnopqrstuvwxyz0123456789") != std::string::npos)
              throw RpcError(v1::INVALID_ARGUMENT, "format '" + ext + "' is not a file extension");
            std::string name = "/tmp/inspectord-mesh-XXXXXX." + ext;
            const int fd = mkstemps(name.data(), static_cast<int>(ext.size() + 1));
            if (fd < 0) throw RpcError(v1::INTERNAL, "cannot create a temporary file");
            temp.file = path = name;
            const bool written = write(fd, req.data().data(), req.data().size()) ==
                                 static_cast<ssize_t>(req.data().size());
            close(fd);
            if (!written) throw RpcError(v1::INTERNAL, "cannot write the temporary mesh file");
          }
          if (path.empty()) throw RpcError(v1::INVALID_ARGUMENT, "LoadMesh needs data or path");
          auto world = std::make_shared<geometry::World>(geometry::LoadWorld(path, o));
          world->obstacles = obstacles;
          Install(std::move(world));
        });
        Describe(*CurrentWorld(), reply);
      });
  d->Register<v1::InfoRequest, v1::WorldInfo>(
      "/insp.v1.World/Info",
      [this](const auto&, auto* reply, CallContext&) { Describe(*CurrentWorld(), reply); });

  d->Register<v1::PlanRequest, v1::PlanReply>(
      "/insp.v1.Planner/Plan", [this](const auto& req, auto* reply, CallContext&) {
        const auto w = CurrentWorld();
        planner::PlannerOptions o;
        if (req.cell_m() != 0.0) o.cell = req.cell_m();
        if (req.time_budget_s() != 0.0) o.time_budget_s = req.time_budget_s();
        std::shared_ptr<const planner::Plan> plan;
        Guard([&] {
          plan = std::make_shared<const planner::Plan>(planner::PlanInspection(*w->world, o));
        });
        uint64_t id;
        {
          std::lock_guard<std::mutex> lock(mutex_);
          id = next_plan_id_++;
          plans_[id] = {w->id, plan};
        }
        reply->set_plan_id(id);
        reply->set_viewpoints(static_cast<int>(plan->viewpoints.size()));
        reply->set_tour_length_m(plan->tour_length_m);
        reply->set_coverage_mesh_pct(plan->coverage_mesh_pct);
        reply->set_observable_triangles(static_cast<int>(plan->m_gp.size()));
        reply->set_unobservable_triangles(static_cast<int>(plan->unobservable.size()));
        reply->set_planning_time_s(plan->planning_time_s);
        reply->set_plan_json(planner::PlanToJson(*plan));
      });
  d->Register<v1::ExportRequest, v1::ExportReply>(
      "/insp.v1.Planner/Export", [this](const auto& req, auto* reply, CallContext&) {
        std::shared_ptr<const planner::Plan> plan;
        {
          std::lock_guard<std::mutex> lock(mutex_);
          const auto it = plans_.find(req.plan_id());
          if (it == plans_.end())
            throw RpcError(v1::NOT_FOUND, "plan " + std::to_string(req.plan_id()) + " not found");
          plan = it->second.second;
        }
        planner::GeoHome home;
        if (req.home_latitude_deg() != 0.0 || req.home_longitude_deg() != 0.0) {
          home.latitude_deg = req.home_latitude_deg();
          home.longitude_deg = req.home_longitude_deg();
          home.altitude_m = req.home_altitude_m();
        }
        Guard([&] {
          if (req.format() == "qgc") {
            reply->set_text(planner::ExportQgcPlan(*plan, home));
          } else if (req.format() == "wpl") {
            reply->set_text(planner::ExportWpl(*plan, home));
          } else if (req.format() == "csv") {
            reply->set_text(planner::ExportCsv(*plan, home));
          } else {
            throw RpcError(v1::INVALID_ARGUMENT,
                           "format '" + req.format() + "': use qgc, wpl or csv");
          }
        });
      });

  d->Register<v1::StartRequest, v1::StartReply>("/insp.v1.Mission/Start", [this](const auto& req,
                                                                                 auto* reply,
                                                                                 CallContext&) {
    mission::ExecutiveOptions o;
    switch (req.method()) {
      case v1::P2P:
        o.method = mission::Method::kP2p;
        break;
      case v1::OFFLINE:
        o.method = mission::Method::kOffline;
        break;
      case v1::ONLINE:
      case v1::METHOD_UNSPECIFIED:
        o.method = mission::Method::kOnline;
        break;
      default:
        throw RpcError(v1::INVALID_ARGUMENT,
                       "method " + std::to_string(req.method()) + " is not p2p/offline/online");
    }
    if (req.time_budget_s() != 0.0) o.time_budget_s = req.time_budget_s();
    if (sessions() >= config_.max_sessions)
      throw RpcError(
          v1::RESOURCE_EXHAUSTED,
          "the server holds its maximum of " + std::to_string(config_.max_sessions) + " sessions");
    const auto w = CurrentWorld();
    const auto plan = PlanFor(w, req.plan_id());
    auto session = std::make_shared<Session>();
    session->world = w;
    Guard([&] { session->executive = std::make_unique<mission::Executive>(*w->world, *plan, o); });
    session->last_used = Clock::now();
    const std::string token = NewToken();
    {
      std::lock_guard<std::mutex> lock(mutex_);
      sessions_[token] = session;
    }
    reply->set_session(token);
    ToProto(plan->home, reply->mutable_home());
    reply->set_segments(static_cast<int>(plan->viewpoints.size()));
    reply->set_period_s(o.mpc.params.h);
  });
  d->Register<v1::StepRequest, v1::StepReply>(
      "/insp.v1.Mission/Step", [this](const auto& req, auto* reply, CallContext& c) {
        const auto s = FindSession(c.session);
        std::lock_guard<std::mutex> lock(s->mutex);
        mission::Executive& e = *s->executive;
        mpc::State x;
        x << req.state().position().x(), req.state().position().y(), req.state().position().z(),
            req.state().velocity().x(), req.state().velocity().y(), req.state().velocity().z();
        if (!std::isfinite(req.time_s()) || !x.allFinite())
          throw RpcError(v1::INVALID_ARGUMENT, "state or time is not finite (NaN or inf)");
        mission::Command cmd;
        Guard([&] {
          if (req.has_photo()) {
            geometry::Photo photo;
            photo.triangles.assign(req.photo().triangles().begin(), req.photo().triangles().end());
            e.ReportPhoto(photo);
          }
          cmd = e.Step(req.time_s(), x);
        });
        reply->set_thrust_n(cmd.input[0]);
        reply->set_roll(cmd.input[1]);
        reply->set_pitch(cmd.input[2]);
        reply->set_yaw(0.0);
        if (cmd.photo) {
          reply->set_take_photo(true);
          ToProto(cmd.photo->position, reply->mutable_photo()->mutable_position());
          reply->mutable_photo()->set_yaw(cmd.photo->yaw);
          reply->mutable_photo()->set_pitch(cmd.photo->pitch);
        }
        reply->set_done(cmd.done);
        reply->set_solve_time_s(cmd.solve.solve_time_s);
        reply->set_solve_status(cmd.solve.message);
        for (const mission::Event& ev : e.TakeEvents()) {
          v1::Event* out = reply->add_events();
          out->set_type(mission::ToString(ev.type));
          out->set_time_s(ev.time_s);
          out->set_segment(ev.segment);
          for (int t : ev.triangles) out->add_triangles(t);
          out->set_detail(ev.detail);
        }
        reply->set_segment(e.segment());
        reply->set_coverage_gp_pct(e.coverage_gp_pct());
        for (const mpc::State& p : e.predicted_states())
          ToProto(p.head<3>(), reply->add_predicted());
        if (config_.pub_endpoint.empty()) return;  // nobody to publish to
        // For viewers on the PUB endpoint.
        v1::Telemetry t;
        t.set_session(c.session);
        t.set_time_s(req.time_s());
        *t.mutable_state() = req.state();
        t.set_segment(e.segment());
        t.set_segments(e.segments());
        t.set_coverage_gp_pct(e.coverage_gp_pct());
        *t.mutable_events() = reply->events();
        *t.mutable_predicted() = reply->predicted();
        t.set_solve_time_s(cmd.solve.solve_time_s);
        t.set_done(cmd.done);
        c.telemetry = t.SerializeAsString();
      });
  d->Register<v1::ReportObstaclesRequest, v1::ReportObstaclesReply>(
      "/insp.v1.Mission/ReportObstacles", [this](const auto& req, auto* reply, CallContext& c) {
        const auto s = FindSession(c.session);
        std::vector<geometry::Ellipsoid> obstacles;
        for (int i = 0; i < req.obstacles_size(); ++i)
          obstacles.push_back(FromProto(req.obstacles(i), i));
        std::lock_guard<std::mutex> lock(s->mutex);
        Guard([&] { s->executive->ReportObstacles(obstacles); });
        reply->set_known_obstacles(static_cast<int>(s->executive->known_obstacles().size()));
      });
  d->Register<v1::StatusRequest, v1::StatusReply>(
      "/insp.v1.Mission/Status", [this](const auto&, auto* reply, CallContext& c) {
        const auto s = FindSession(c.session);
        std::lock_guard<std::mutex> lock(s->mutex);
        const mission::Executive& e = *s->executive;
        reply->set_segment(e.segment());
        reply->set_segments(e.segments());
        reply->set_coverage_gp_pct(e.coverage_gp_pct());
        reply->set_coverage_feasible_pct(e.coverage_feasible_pct());
        reply->set_photos(e.photos());
        reply->set_done(e.done());
      });
  d->Register<v1::ReportRequest, v1::ReportReply>(
      "/insp.v1.Mission/Report", [this](const auto&, auto* reply, CallContext& c) {
        const auto s = FindSession(c.session);
        std::lock_guard<std::mutex> lock(s->mutex);
        const mission::Executive& e = *s->executive;
        reply->set_coverage_gp_pct(e.coverage_gp_pct());
        reply->set_coverage_feasible_pct(e.coverage_feasible_pct());
        reply->set_coverage_mesh_pct(e.coverage_mesh_pct());
        reply->set_infeasible_triangles(static_cast<int>(e.infeasible().size()));
        reply->set_score(e.score());
        reply->set_photos(e.photos());
        reply->set_done(e.done());
        nlohmann::json infeasible = nlohmann::json::array();
        for (const auto& t : e.infeasible())
          infeasible.push_back({{"triangle", t.triangle}, {"reason", t.reason}});
        reply->set_infeasible_json(infeasible.dump());
      });
  d->Register<v1::StopRequest, v1::StopReply>("/insp.v1.Mission/Stop",
                                              [this](const auto&, auto*, CallContext& c) {
                                                FindSession(c.session);
                                                std::lock_guard<std::mutex> lock(mutex_);
                                                sessions_.erase(c.session);
                                              });
  d->CheckComplete({"insp.v1.Health", "insp.v1.World", "insp.v1.Planner", "insp.v1.Mission"});
}

}  // namespace insp::service
