#include "insp/mission/simulator.h"

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <utility>

namespace insp::mission {

using Eigen::Vector3d;
using mpc::Input;
using mpc::State;

bool SimulatorOptions::IsValid(std::string* why) const {
  if (!params.IsValid(why)) return false;
  auto fail = [&](const std::string& text) {
    *why = text;
    return false;
  };
  if (!std::isfinite(yaw)) return fail("yaw must be finite");
  if (!(integration_step_s > 0.0) || integration_step_s > params.h)
    return fail("integration_step_s must be in (0, h]");
  if (!(sensor_range_m >= 0.0) || !std::isfinite(sensor_range_m))
    return fail("sensor_range_m must be finite and >= 0");
  if (!(drag_coefficient >= 0.0) || !std::isfinite(drag_coefficient))
    return fail("drag_coefficient must be finite and >= 0");
  if (!(wind_force_sigma_n >= 0.0) || !std::isfinite(wind_force_sigma_n))
    return fail("wind_force_sigma_n must be finite and >= 0");
  if (!(wind_time_constant_s > 0.0) || !std::isfinite(wind_time_constant_s))
    return fail("wind_time_constant_s must be finite and > 0");
  if (range_sensor && !range_sensor->IsValid(why)) {
    *why = "range_sensor: " + *why;
    return false;
  }
  return true;
}

Simulator::Simulator(std::shared_ptr<const geometry::World> truth, const State& x0,
                     const SimulatorOptions& options, double t0)
    : truth_(std::move(truth)), options_(options), x_(x0), time_(t0), rng_(options.seed) {
  if (!std::isfinite(t0)) throw std::invalid_argument("simulator start time is not finite");
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("simulator options: " + why);
  if (!x0.allFinite()) {
    std::ostringstream s;
    s << x0.transpose();
    throw std::invalid_argument("simulator start state [" + s.str() + "] is not finite");
  }
  applied_ = Input(mpc::HoverThrust(options.params.mass, options.params.gravity), 0.0, 0.0);
  sensed_.assign(truth_->obstacles.size() + truth_->solids.size(), 0);
  if (options.range_sensor) {
    sensor_ = std::make_unique<geometry::RangeSensor>(truth_, *options.range_sensor);
    next_scan_ = t0;
  }
  min_mesh_ = mesh_clearance();
  min_obstacle_ = obstacle_clearance();
  CheckContacts();
}

void Simulator::Command(const Input& u, double latency_s) {
  if (!u.allFinite() || !std::isfinite(latency_s) || latency_s < 0.0)
    throw std::invalid_argument("simulator command or latency is not finite");
  const mpc::MpcParameters& p = options_.params;
  const Input clamped(std::clamp(u[0], 0.0, p.max_thrust),
                      std::clamp(u[1], -p.max_tilt, p.max_tilt),
                      std::clamp(u[2], -p.max_tilt, p.max_tilt));
  const double dt = options_.integration_step_s;
  const double delay = std::ceil(latency_s / dt - 1e-9) * dt;
  pending_.emplace_back(time_ + delay, clamped);
}

State Simulator::Derivative(const State& x, const Input& u) const {
  const mpc::MpcParameters& p = options_.params;
  const mpc::Acceleration a = mpc::ComputeAcceleration(u, options_.yaw, p.mass, p.gravity);
  const Vector3d v = x.tail<3>();
  const Vector3d drag = -options_.drag_coefficient * v.norm() * v;
  State d;
  d.head<3>() = v;
  d.tail<3>() = a.value + (drag + wind_) / p.mass;
  return d;
}

void Simulator::Advance(double duration_s) {
  if (!(duration_s >= 0.0) || !std::isfinite(duration_s))
    throw std::invalid_argument("simulator duration must be finite and >= 0");
  const double dt = options_.integration_step_s;
  const long steps = std::lround(duration_s / dt);
  std::normal_distribution<double> gauss(0.0, 1.0);
  const double tau = options_.wind_time_constant_s, sigma = options_.wind_force_sigma_n;
  const double decay = std::exp(-dt / tau), kick = sigma * std::sqrt(1.0 - decay * decay);
  for (long s = 0; s < steps; ++s) {
    while (!pending_.empty() && pending_.front().first <= time_ + 1e-12) {
      applied_ = pending_.front().second;
      pending_.pop_front();
    }
    if (sigma > 0.0) {  // exact discretisation of the OU process
      for (int i = 0; i < 3; ++i) wind_[i] = decay * wind_[i] + kick * gauss(rng_);
    }
    // RK4 (the input and the wind are held over the step).
    const State k1 = Derivative(x_, applied_);
    const State k2 = Derivative(x_ + 0.5 * dt * k1, applied_);
    const State k3 = Derivative(x_ + 0.5 * dt * k2, applied_);
    const State k4 = Derivative(x_ + dt * k3, applied_);
    x_ += dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    time_ += dt;
    CheckContacts();
    if (sensor_ && time_ >= next_scan_ - 1e-9) Scan();
  }
}

void Simulator::Scan() {
  next_scan_ += sensor_->period_s();
  geometry::SensorPose pose;
  pose.position = x_.head<3>();
  if (options_.range_sensor->kind == geometry::RangeSensorKind::kDepthCamera) {
    const Vector3d v(x_[3], x_[4], 0.0);
    if (v.norm() > 0.3) sensor_heading_ = v.normalized();  // hovering: the last heading
    const Vector3d x = sensor_heading_, z = Vector3d::UnitZ();
    pose.rotation.col(0) = x;
    pose.rotation.col(1) = z.cross(x);
    pose.rotation.col(2) = z;
  }
  geometry::SimulatedScan scan = sensor_->Scan(pose, scan_index_++, time_);
  if (scan.dropped) return;
  constexpr double kVoxel = 0.05;
  for (const geometry::ReturnTruth& t : scan.truth) {
    if (t.source != geometry::ReturnTruth::Source::kObstacle) continue;
    // 21 bits per axis: ±52 km at 5 cm.
    const Eigen::Vector3d c = (t.true_point / kVoxel).array().floor();
    const int64_t key = ((static_cast<int64_t>(c.x()) & 0x1fffff) << 42) |
                        ((static_cast<int64_t>(c.y()) & 0x1fffff) << 21) |
                        (static_cast<int64_t>(c.z()) & 0x1fffff);
    if (seen_voxels_.insert(key).second) seen_points_.push_back({t.obstacle, t.true_point});
  }
  scans_.push_back(std::move(scan));
}

std::vector<geometry::SimulatedScan> Simulator::TakeScans() { return std::exchange(scans_, {}); }

double Simulator::mesh_clearance() const {
  return truth_->index->SphereClearance(x_.head<3>(), options_.params.drone_radius);
}

double Simulator::obstacle_clearance() const {
  double c = geometry::kInfinity;
  for (const geometry::Ellipsoid& e : truth_->obstacles)
    c = std::min(c, e.SignedDistance(x_.head<3>()) - options_.params.drone_radius);
  if (truth_->solids_index)  // the true shapes: negative inside a solid
    c = std::min(c,
                 truth_->solids_index->SphereClearance(x_.head<3>(), options_.params.drone_radius));
  return c;
}

void Simulator::CheckContacts() {
  const double mesh = mesh_clearance(), obstacle = obstacle_clearance();
  min_mesh_ = std::min(min_mesh_, mesh);
  min_obstacle_ = std::min(min_obstacle_, obstacle);
  const bool contact = mesh < 0.0 || obstacle < 0.0;
  if (contact && !in_contact_) ++collisions_;
  in_contact_ = contact;
  const bool ground = x_.z() - options_.params.drone_radius < truth_->ground_z;
  if (ground && !on_ground_) ++ground_contacts_;
  on_ground_ = ground;
}

std::vector<geometry::Ellipsoid> Simulator::NewlySensed() {
  std::vector<geometry::Ellipsoid> out;
  const geometry::Vec3 p = x_.head<3>();
  const size_t ellipsoids = truth_->obstacles.size();
  for (size_t q = 0; q < ellipsoids; ++q) {
    if (sensed_[q]) continue;
    if (truth_->obstacles[q].SignedDistance(p) <= options_.sensor_range_m) {
      sensed_[q] = 1;
      out.push_back(truth_->obstacles[q]);
    }
  }
  for (size_t s = 0; s < truth_->solids.size(); ++s) {
    if (sensed_[ellipsoids + s]) continue;
    const geometry::SolidObstacle& solid = truth_->solids[s];
    // The enclosing ellipsoid contains the solid, so beyond range of it is beyond range of the
    // solid: the triangle-by-triangle distance is needed only close by.
    if (solid.enclosing.SignedDistance(p) > options_.sensor_range_m) continue;
    if (solid.SurfaceDistance(p) <= options_.sensor_range_m) {
      sensed_[ellipsoids + s] = 1;
      out.push_back(solid.enclosing);
    }
  }
  return out;
}

geometry::Photo Simulator::TakePhoto(const geometry::CameraPose& pose,
                                     const geometry::CoverageOptions& options) const {
  return geometry::TakePhoto(*truth_->index, truth_->obstacles, pose, options,
                             truth_->solids_index.get());
}

}  // namespace insp::mission
