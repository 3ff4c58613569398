// The simulator core (SPEC §2, insp-sim): the true dynamics (1-3) integrated with RK4 at a
// step much finer than the controller's h (1 ms), optional quadratic drag and a seeded wind
// force (Ornstein–Uhlenbeck), the true world with every obstacle, a sensor range inside which
// obstacles become known, command latency (a command takes effect only after the
// controller's measured solve time, rounded up to the integration step) and collision
// detection on the true world at every integration step, and optionally a range sensor that
// scans the true world at its rate.
#pragma once

#include <deque>
#include <memory>
#include <random>
#include <optional>
#include <string>
#include <unordered_set>
#include <vector>

#include "insp/geometry/coverage.h"
#include "insp/geometry/range_sensor.h"
#include "insp/geometry/world.h"
#include "insp/mpc/dynamics.h"
#include "insp/mpc/parameters.h"

namespace insp::mission {

struct SimulatorOptions {
  mpc::MpcParameters params;         // mass, gravity, drone radius, thrust and tilt limits
  double yaw = 0.0;                  // held (§6-1)
  double integration_step_s = 1e-3;  // RK4 step
  double sensor_range_m = 10.0;      // LIDAR range (Table 1-2): obstacle surface within this
  double drag_coefficient = 0.0;     // N/(m/s)², quadratic drag of the true dynamics
  double wind_force_sigma_n = 0.0;   // stationary std of the wind force per axis (N)
  double wind_time_constant_s = 2.0;
  unsigned seed = 1;
  /// A range sensor on the drone (issue 16), scanning the true world at its rate: a LiDAR
  /// upright at the drone's centre, or a depth camera looking the way the drone flies (its
  /// heading held while it hovers). nullopt: no scans.
  std::optional<geometry::RangeSensorOptions> range_sensor;

  bool IsValid(std::string* why) const;
};

class Simulator {
 public:
  /// Starts at x0 at time `t0` (a resumed mission goes on from its clock) with the hover
  /// command. Throws std::invalid_argument for bad options or a non-finite x0 or t0.
  Simulator(std::shared_ptr<const geometry::World> truth, const mpc::State& x0,
            const SimulatorOptions& options, double t0 = 0.0);

  /// `u` (clamped to the thrust and tilt limits) takes effect `latency_s` from now, rounded up
  /// to the integration step. Throws std::invalid_argument for a non-finite command.
  void Command(const mpc::Input& u, double latency_s);
  /// Integrates for `duration_s` (rounded to whole integration steps).
  void Advance(double duration_s);

  double time() const { return time_; }
  const mpc::State& state() const { return x_; }
  const geometry::World& truth() const { return *truth_; }

  /// The obstacles whose surface came within sensor range since the last call, as the
  /// ellipsoids to report: a true ellipsoid itself, a solid as its `enclosing` one (the
  /// controller knows ellipsoids only). Ellipsoids first, then solids, each in the truth's
  /// order; each obstacle is reported once.
  std::vector<geometry::Ellipsoid> NewlySensed();
  /// The range scans taken since the last call (options.range_sensor; dropped scans are left
  /// out), each from where the drone was at its time, and what each return truly hit.
  std::vector<geometry::SimulatedScan> TakeScans();
  bool has_range_sensor() const { return sensor_ != nullptr; }
  /// Every true obstacle surface point the sensor returned so far, one per 5 cm voxel
  /// (noise-free), with the obstacle it is on: the reference the fitted obstacles are
  /// measured against.
  struct SeenPoint {
    int obstacle = -1;  // the numbering of geometry::ReturnTruth::obstacle
    geometry::Vec3 point = geometry::Vec3::Zero();
  };
  const std::vector<SeenPoint>& seen_obstacle_points() const { return seen_points_; }
  /// The truth photo from `pose`: every obstacle (ellipsoids and solids), the real mesh.
  geometry::Photo TakePhoto(const geometry::CameraPose& pose,
                            const geometry::CoverageOptions& options) const;

  /// Distance from the drone sphere to the mesh / the nearest true obstacle — an ellipsoid or a
  /// solid's mesh — now (negative: penetration), and their minima over the run.
  double mesh_clearance() const;
  double obstacle_clearance() const;
  double min_mesh_clearance() const { return min_mesh_; }
  double min_obstacle_clearance() const { return min_obstacle_; }
  /// Contacts started with the mesh or a true obstacle (a contact lasting many steps counts
  /// once), and with the ground.
  int collisions() const { return collisions_; }
  int ground_contacts() const { return ground_contacts_; }

 private:
  mpc::State Derivative(const mpc::State& x, const mpc::Input& u) const;
  void CheckContacts();
  void Scan();

  std::shared_ptr<const geometry::World> truth_;
  SimulatorOptions options_;
  mpc::State x_;
  double time_ = 0.0;
  mpc::Input applied_;
  std::deque<std::pair<double, mpc::Input>> pending_;  // (time it takes effect, command)
  Eigen::Vector3d wind_ = Eigen::Vector3d::Zero();
  std::mt19937 rng_;
  std::vector<char> sensed_;
  std::unique_ptr<geometry::RangeSensor> sensor_;
  double next_scan_ = 0.0;
  int64_t scan_index_ = 0;
  geometry::Vec3 sensor_heading_ = geometry::Vec3::UnitX();
  std::vector<geometry::SimulatedScan> scans_;
  std::vector<SeenPoint> seen_points_;
  std::unordered_set<int64_t> seen_voxels_;
  double min_mesh_, min_obstacle_;
  bool in_contact_ = false, on_ground_ = false;
  int collisions_ = 0, ground_contacts_ = 0;
};

}  // namespace insp::mission
