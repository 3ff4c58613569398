#include "insp/mpc/static_optimizer.h"

#include <IpIpoptApplication.hpp>
#include <IpTNLP.hpp>

#include <cmath>
#include <random>
#include <sstream>
#include <stdexcept>

#include "problem_internal.h"

namespace insp::mpc {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;
constexpr double kInf = 2e19;  // Ipopt's infinity

// min J(P) over P ∈ R³ s.t. level_q(P) ≥ 1 (inflated obstacles), d_mesh(P) ≥ r_drone.
class ViewpointNlp : public Ipopt::TNLP {
 public:
  ViewpointNlp(const InformationCost& information, const geometry::MeshIndex* mesh,
               const std::vector<geometry::Ellipsoid>& obstacles, const StaticOptions& options)
      : information_(information), mesh_(mesh), obstacles_(obstacles), options_(options) {
    for (const geometry::Ellipsoid& e : obstacles)
      metrics_.push_back(internal::InflatedMetric(e, options.params.drone_radius));
  }

  Vector3d start = Vector3d::Zero(), solution = Vector3d::Zero();
  double cost = 0.0;
  int iterations = 0;

  int constraints() const { return static_cast<int>(obstacles_.size()) + (mesh_ ? 1 : 0); }

  bool get_nlp_info(Ipopt::Index& n, Ipopt::Index& m, Ipopt::Index& nnz_jac, Ipopt::Index& nnz_h,
                    IndexStyleEnum& style) override {
    n = 3;
    m = constraints();
    nnz_jac = 3 * m;
    nnz_h = 6;
    style = C_STYLE;
    return true;
  }
  bool get_bounds_info(Ipopt::Index, Ipopt::Number* x_l, Ipopt::Number* x_u, Ipopt::Index m,
                       Ipopt::Number* g_l, Ipopt::Number* g_u) override {
    const bool box = !options_.workspace.IsEmpty();
    for (int i = 0; i < 3; ++i) {
      x_l[i] = box ? options_.workspace.min[i] : -kInf;
      x_u[i] = box ? options_.workspace.max[i] : kInf;
    }
    for (int c = 0; c < m; ++c) {
      const bool is_mesh = mesh_ && c == m - 1;
      g_l[c] = is_mesh ? options_.params.drone_radius : 1.0;
      g_u[c] = kInf;
    }
    return true;
  }
  bool get_starting_point(Ipopt::Index, bool, Ipopt::Number* x, bool, Ipopt::Number*,
                          Ipopt::Number*, Ipopt::Index, bool, Ipopt::Number*) override {
    for (int i = 0; i < 3; ++i) x[i] = start[i];
    return true;
  }
  bool eval_f(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Number& f) override {
    f = Objective(x, false).value;
    return std::isfinite(f);
  }
  bool eval_grad_f(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Number* g) override {
    const Evaluation e = Objective(x, true);
    for (int i = 0; i < 3; ++i) g[i] = e.gradient[i];
    return true;
  }
  bool eval_g(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Index m,
              Ipopt::Number* g) override {
    const Vector3d p(x[0], x[1], x[2]);
    for (size_t q = 0; q < obstacles_.size(); ++q) {
      const Vector3d w = p - obstacles_[q].centre;
      g[q] = w.dot(metrics_[q] * w);
    }
    if (mesh_) g[m - 1] = internal::MeasureMeshClearance(*mesh_, p).distance;
    return true;
  }
  bool eval_jac_g(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Index m, Ipopt::Index,
                  Ipopt::Index* rows, Ipopt::Index* cols, Ipopt::Number* values) override {
    if (values == nullptr) {
      for (int c = 0; c < m; ++c) {
        for (int j = 0; j < 3; ++j) rows[3 * c + j] = c, cols[3 * c + j] = j;
      }
      return true;
    }
    const Vector3d p(x[0], x[1], x[2]);
    for (size_t q = 0; q < obstacles_.size(); ++q) {
      const Vector3d d = 2.0 * metrics_[q] * (p - obstacles_[q].centre);
      for (int j = 0; j < 3; ++j) values[3 * q + static_cast<size_t>(j)] = d[j];
    }
    if (mesh_) {
      const Vector3d d = internal::MeasureMeshClearance(*mesh_, p).gradient;
      for (int j = 0; j < 3; ++j) values[3 * (m - 1) + j] = d[j];
    }
    return true;
  }
  bool eval_h(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Number sigma, Ipopt::Index,
              const Ipopt::Number* lambda, bool, Ipopt::Index, Ipopt::Index* rows,
              Ipopt::Index* cols, Ipopt::Number* values) override {
    int idx = 0;
    if (values == nullptr) {
      for (int i = 0; i < 3; ++i) {
        for (int j = 0; j <= i; ++j) rows[idx] = i, cols[idx] = j, ++idx;
      }
      return true;
    }
    const Vector3d p(x[0], x[1], x[2]);
    Matrix3d H = sigma * Objective(x, true).hessian;
    for (size_t q = 0; q < obstacles_.size(); ++q) H += lambda[q] * 2.0 * metrics_[q];
    if (mesh_) H += lambda[constraints() - 1] * internal::MeasureMeshClearance(*mesh_, p).hessian;
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j <= i; ++j) values[idx++] = H(i, j);
    }
    return true;
  }
  bool intermediate_callback(Ipopt::AlgorithmMode, Ipopt::Index iter, Ipopt::Number, Ipopt::Number,
                             Ipopt::Number, Ipopt::Number, Ipopt::Number, Ipopt::Number,
                             Ipopt::Number, Ipopt::Number, Ipopt::Index, const Ipopt::IpoptData*,
                             Ipopt::IpoptCalculatedQuantities*) override {
    iterations = iter;
    return true;
  }
  void finalize_solution(Ipopt::SolverReturn, Ipopt::Index, const Ipopt::Number* x,
                         const Ipopt::Number*, const Ipopt::Number*, Ipopt::Index,
                         const Ipopt::Number*, const Ipopt::Number*, Ipopt::Number obj,
                         const Ipopt::IpoptData*, Ipopt::IpoptCalculatedQuantities*) override {
    solution = Vector3d(x[0], x[1], x[2]);
    cost = obj;
  }

  // J at x: information cost + obstacle and mesh potentials.
  Evaluation Objective(const Ipopt::Number* x, bool derivatives) const {
    const Vector3d p(x[0], x[1], x[2]);
    Evaluation e;
    if (derivatives) {
      e = information_.Evaluate(p);
    } else {
      e.value = information_.Value(p);
    }
    const internal::MeshClearance c =
        mesh_ ? internal::MeasureMeshClearance(*mesh_, p) : internal::MeshClearance{};
    internal::AddPotentials(p, obstacles_, mesh_ ? &c : nullptr, options_.params, derivatives, &e);
    return e;
  }

  // Every hard constraint at p (with a small tolerance for Ipopt's interior iterates).
  bool Feasible(const Vector3d& p) const {
    for (size_t q = 0; q < obstacles_.size(); ++q) {
      const Vector3d w = p - obstacles_[q].centre;
      if (w.dot(metrics_[q] * w) < 1.0 - 1e-6) return false;
    }
    if (mesh_ &&
        internal::MeasureMeshClearance(*mesh_, p).distance < options_.params.drone_radius - 1e-6)
      return false;
    const geometry::Box& box = options_.workspace;
    return box.IsEmpty() || ((p.array() >= box.min.array() - 1e-6).all() &&
                             (p.array() <= box.max.array() + 1e-6).all());
  }

 private:
  const InformationCost& information_;
  const geometry::MeshIndex* mesh_;
  const std::vector<geometry::Ellipsoid>& obstacles_;
  const StaticOptions& options_;
  std::vector<Matrix3d> metrics_;
};

}  // namespace

bool StaticOptions::IsValid(std::string* why) const {
  if (!params.IsValid(why)) return false;
  if (stall_limit < 0 || max_iterations < 1) {
    *why = "stall_limit must be >= 0 and max_iterations >= 1";
    return false;
  }
  if (!(noise_m >= 0.0) || !std::isfinite(noise_m) || !(improvement >= 0.0)) {
    *why = "noise_m and improvement must be finite and >= 0";
    return false;
  }
  return true;
}

StaticResult OptimiseViewpoint(const InformationCost& information, const geometry::MeshIndex* mesh,
                               const std::vector<geometry::Ellipsoid>& obstacles,
                               const Vector3d& start, const StaticOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("static optimiser options: " + why);
  if (!start.allFinite()) {
    std::ostringstream s;
    s << start.transpose();
    throw std::invalid_argument("static optimiser start [" + s.str() + "] is not finite");
  }
  for (const geometry::Ellipsoid& e : obstacles) e.Validate();
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app;
  const internal::ReleaseUnderIpoptLock<Ipopt::SmartPtr<Ipopt::IpoptApplication>> release{app};
  {
    const std::lock_guard<std::mutex> lock(internal::IpoptMutex());
    app = IpoptApplicationFactory();
    Ipopt::OptionsList& o = *app->Options();
    o.SetIntegerValue("print_level", 0);
    o.SetStringValue("sb", "yes");
    o.SetIntegerValue("max_iter", options.max_iterations);
    o.SetNumericValue("tol", 1e-7);
    o.SetStringValue("mu_strategy", "adaptive");
    if (app->Initialize() != Ipopt::Solve_Succeeded)
      throw std::runtime_error("Ipopt did not initialise");
  }
  Ipopt::SmartPtr<ViewpointNlp> nlp = new ViewpointNlp(information, mesh, obstacles, options);
  StaticResult best;
  bool have_best = false;
  std::mt19937 rng(options.seed);
  std::normal_distribution<double> noise(0.0, options.noise_m);
  Vector3d from = start;
  for (int stalls = 0; stalls <= options.stall_limit;) {
    nlp->start = from;
    Ipopt::ApplicationReturnStatus rc;
    {
      std::lock_guard<std::mutex> lock(internal::IpoptMutex());
      rc = app->OptimizeTNLP(Ipopt::SmartPtr<Ipopt::TNLP>(GetRawPtr(nlp)));
    }
    ++best.local_solves;
    best.ipopt_iterations += nlp->iterations;
    const bool solved = rc == Ipopt::Solve_Succeeded || rc == Ipopt::Solved_To_Acceptable_Level ||
                        rc == Ipopt::Maximum_Iterations_Exceeded;
    const bool feasible = solved && nlp->solution.allFinite() && nlp->Feasible(nlp->solution);
    const double cost = feasible ? nlp->Objective(nlp->solution.data(), false).value : 0.0;
    if (feasible &&
        (!have_best || cost < best.cost - options.improvement * (1.0 + std::abs(best.cost)))) {
      best.position = nlp->solution;
      best.cost = cost;
      best.feasible = true;
      have_best = true;
      stalls = 0;
    } else {
      ++stalls;
    }
    // The next restart: the best point so far (else the start) with seeded noise.
    from = (have_best ? best.position : start) + Vector3d(noise(rng), noise(rng), noise(rng));
  }
  if (!have_best) {  // no local solve ended feasible: report the start as it is
    best.position = start;
    best.cost = nlp->Objective(start.data(), false).value;
    best.feasible = nlp->Feasible(start);
  }
  return best;
}

}  // namespace insp::mpc
