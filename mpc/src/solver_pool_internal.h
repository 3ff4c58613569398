// A controller whose Ipopt problem lives in a solver host process (solver_pool.h); the
// MpcController forwards to it when hosts run.
#pragma once

#include <memory>
#include <optional>
#include <vector>

#include "insp/mpc/controller.h"

namespace insp::mpc::internal {

class RemoteController {
 public:
  /// Null when no solver hosts run.
  static std::unique_ptr<RemoteController> CreateIfHosted(
      const MpcOptions& options, std::shared_ptr<const geometry::MeshIndex> mesh,
      const std::vector<geometry::Ellipsoid>& obstacles);
  ~RemoteController();
  RemoteController(const RemoteController&) = delete;
  RemoteController& operator=(const RemoteController&) = delete;

  void SetInformation(std::shared_ptr<const InformationCost> information);
  void SetTarget(std::optional<Eigen::Vector3d> target) { target_ = target; }
  void SetObstacles(std::vector<geometry::Ellipsoid> obstacles);
  void SetMovingSpheres(std::vector<MovingSphere> spheres);
  /// The host's solve; when the host died, hover (fallback) and rebuild there next time.
  Input Solve(const State& x, MpcSummary* summary, std::vector<State>* predicted);

 private:
  RemoteController() = default;
  MpcOptions options_;
  std::shared_ptr<const geometry::MeshIndex> mesh_;
  std::vector<geometry::Ellipsoid> obstacles_;
  std::vector<MovingSphere> movers_;
  std::shared_ptr<const InformationCost> information_;
  std::optional<Eigen::Vector3d> target_;
  bool obstacles_changed_ = false, information_changed_ = false, movers_changed_ = false;
  int host_ = -1;
  uint64_t id_ = 0;
  uint64_t generation_ = 0;  // of the host it was created in (0: not created there)
};

}  // namespace insp::mpc::internal
