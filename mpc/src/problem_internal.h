// The MPC's nonlinear program in plain arrays (no Ipopt types): variables, bounds,
// constraints, exact sparse first and second derivatives. The Ipopt TNLP adapter in
// controller.cc forwards to it; tests check it against finite differences.
#pragma once

#include <memory>
#include <mutex>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "insp/geometry/ellipsoid.h"
#include "insp/geometry/mesh_index.h"
#include "insp/mpc/controller.h"

namespace insp::mpc::internal {

/// MUMPS in Debian's Ipopt 3.11.9 is not thread-safe (nor, it turned out, is creating and
/// initialising applications concurrently with a solve): every Ipopt call in the process —
/// creating, initialising, optimising and releasing an application, whose release runs
/// MUMPS' JOB = −2 — holds this lock.
std::mutex& IpoptMutex();

/// Releases an Ipopt object under the lock (a scope guard for locals).
template <typename T>
struct ReleaseUnderIpoptLock {
  T& object;
  ~ReleaseUnderIpoptLock() {
    std::lock_guard<std::mutex> lock(IpoptMutex());
    object = nullptr;
  }
};

/// The repulsive potential φ(d) of (4-25)/(4-27) with dφ/dd and d²φ/dd².
struct Potential {
  double v, d1, d2;
};
Potential RepulsivePotential(double d, double D);

/// Distance to the mesh (signed when closed), its gradient n and its Hessian: 0 where a face's
/// interior is nearest, (I − n nᵀ − u uᵀ)/d where an edge (direction u) is, (I − n nᵀ)/d where
/// a vertex is.
struct MeshClearance {
  double distance = 0.0;
  Eigen::Vector3d gradient = Eigen::Vector3d::UnitZ();
  Eigen::Matrix3d hessian = Eigen::Matrix3d::Zero();
};

/// Adds the obstacle potentials (4-25) and, when `mesh` is given, the mesh potential (4-27) at
/// `pos` to *out; value only unless `derivatives`.
void AddPotentials(const Eigen::Vector3d& pos, const std::vector<geometry::Ellipsoid>& obstacles,
                   const MeshClearance* mesh, const MpcParameters& p, bool derivatives,
                   Evaluation* out);

/// M'ᵀM' of the conservatively inflated ellipsoid: (P − O)ᵀ M'ᵀM' (P − O) ≥ 1 keeps the
/// drone sphere outside.
Eigen::Matrix3d InflatedMetric(const geometry::Ellipsoid& e, double drone_radius);

MeshClearance MeasureMeshClearance(const geometry::MeshIndex& mesh, const Eigen::Vector3d& pos);

class MpcProblem {
 public:
  MpcProblem(const MpcOptions& options, const geometry::MeshIndex* mesh,
             const std::vector<geometry::Ellipsoid>& obstacles, const InformationCost* information,
             std::optional<Eigen::Vector3d> target, const State& x0,
             std::vector<MovingSphere> movers = {});

  int n() const { return n_; }
  int m() const { return m_; }
  int X(int k) const { return 6 * k; }
  int U(int k) const { return 6 * (N_ + 1) + 3 * k; }
  int horizon() const { return N_; }
  /// A new MPC iteration on the same structure (same obstacles and mesh): new initial
  /// state, target and information cost; the derivative caches are dropped.
  void Reset(const State& x0, std::optional<Eigen::Vector3d> target,
             const InformationCost* information);
  /// New centres for the same number of moving spheres (std::invalid_argument otherwise).
  void MoveSpheres(std::vector<MovingSphere> movers);

  void Bounds(double* x_l, double* x_u, double* g_l, double* g_u) const;
  double F(const double* z);
  void GradF(const double* z, double* grad);
  void G(const double* z, double* g);
  int JacobianNonZeros() const { return static_cast<int>(jac_rows_.size()); }
  void JacobianStructure(int* rows, int* cols) const;
  void JacobianValues(const double* z, double* values);
  int HessianNonZeros() const { return static_cast<int>(hess_rows_.size()); }
  void HessianStructure(int* rows, int* cols) const;
  /// Lower triangle of σ ∇²f + Σ λ_i ∇²g_i.
  void HessianValues(const double* z, double sigma, const double* lambda, double* values);

 private:
  struct StageCache {
    Evaluation objective;  // position part of the objective at p_k
    std::vector<double> obstacle_level;
    std::vector<Eigen::Vector3d> obstacle_grad;
    std::vector<double> mover_level;  // |p − c|² / (r_drone + r)², ≥ 1 outside
    std::vector<Eigen::Vector3d> mover_grad;
    MeshClearance mesh;
  };
  // What is cached for z_cache_: constraints (dynamics, clearances), + objective value,
  // + objective gradient and Hessian. Line-search trial points need only the first two.
  enum class Need { kConstraints, kValue, kDerivatives };
  void Update(const double* z, Need need);
  void UpdateConstraints(const double* z);
  void UpdateObjective(const double* z, bool derivatives);
  void BuildStructure();
  int HessState(int k, int i, int j) const;  // index into the values of the state block entry
  int HessInput(int k, int i, int j) const;

  MpcOptions options_;
  const geometry::MeshIndex* mesh_;
  std::vector<geometry::Ellipsoid> obstacles_;    // as given (potential)
  std::vector<Eigen::Matrix3d> inflated_metric_;  // M'ᵀM' of the inflated ellipsoids
  std::vector<MovingSphere> movers_;
  std::vector<double> mover_scale_;  // 1 / (r_drone + r)²
  const InformationCost* information_;
  std::optional<Eigen::Vector3d> target_;
  State x0_;
  int N_, n_, m_, per_stage_;
  std::vector<int> jac_rows_, jac_cols_, hess_rows_, hess_cols_;
  std::vector<double> z_cache_;
  Need have_ = Need::kConstraints;
  std::vector<StageCache> stages_;
  std::vector<Acceleration> accel_;
};

/// Ipopt's own derivative checker (second order, at z0, no perturbation of the point) on
/// this problem: the number of errors it reports; its report is appended to *log.
int IpoptDerivativeCheck(MpcProblem* problem, const std::vector<double>& z0, std::string* log);

}  // namespace insp::mpc::internal
