// MpcController and the Ipopt TNLP adapter (Ipopt types stay in this file).
#include "insp/mpc/controller.h"

#include <IpIpoptApplication.hpp>
#include <IpTNLP.hpp>

#include <chrono>
#include <cmath>
#include <mutex>
#include <sstream>
#include <stdexcept>

#include "problem_internal.h"

namespace insp::mpc {
namespace {

using Clock = std::chrono::steady_clock;

// MUMPS in Debian's Ipopt 3.11.9 is not thread-safe: one solve at a time per process.
std::mutex& IpoptMutex() {
  static std::mutex m;
  return m;
}

// Primal and dual iterate kept between solves for the warm start.
struct Iterate {
  std::vector<double> z, z_l, z_u, lambda;
  bool valid() const { return !z.empty(); }
};

class Adapter : public Ipopt::TNLP {
 public:
  Adapter(internal::MpcProblem* problem, const Iterate* warm, Clock::time_point deadline)
      : p_(problem), warm_(warm), deadline_(deadline) {}

  bool get_nlp_info(Ipopt::Index& n, Ipopt::Index& m, Ipopt::Index& nnz_jac, Ipopt::Index& nnz_h,
                    IndexStyleEnum& style) override {
    n = p_->n();
    m = p_->m();
    nnz_jac = p_->JacobianNonZeros();
    nnz_h = p_->HessianNonZeros();
    style = C_STYLE;
    return true;
  }
  bool get_bounds_info(Ipopt::Index, Ipopt::Number* x_l, Ipopt::Number* x_u, Ipopt::Index,
                       Ipopt::Number* g_l, Ipopt::Number* g_u) override {
    p_->Bounds(x_l, x_u, g_l, g_u);
    return true;
  }
  bool get_starting_point(Ipopt::Index n, bool init_x, Ipopt::Number* x, bool init_z,
                          Ipopt::Number* z_l, Ipopt::Number* z_u, Ipopt::Index m, bool init_lambda,
                          Ipopt::Number* lambda) override {
    if (init_x) std::copy(warm_->z.begin(), warm_->z.begin() + n, x);
    if (init_z) {
      if (warm_->z_l.empty()) return false;
      std::copy(warm_->z_l.begin(), warm_->z_l.begin() + n, z_l);
      std::copy(warm_->z_u.begin(), warm_->z_u.begin() + n, z_u);
    }
    if (init_lambda) {
      if (warm_->lambda.empty()) return false;
      std::copy(warm_->lambda.begin(), warm_->lambda.begin() + m, lambda);
    }
    return true;
  }
  bool eval_f(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Number& f) override {
    f = p_->F(x);
    return std::isfinite(f);
  }
  bool eval_grad_f(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Number* g) override {
    p_->GradF(x, g);
    return true;
  }
  bool eval_g(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Index, Ipopt::Number* g) override {
    p_->G(x, g);
    return true;
  }
  bool eval_jac_g(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Index, Ipopt::Index,
                  Ipopt::Index* rows, Ipopt::Index* cols, Ipopt::Number* values) override {
    if (values == nullptr) {
      p_->JacobianStructure(rows, cols);
    } else {
      p_->JacobianValues(x, values);
    }
    return true;
  }
  bool eval_h(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Number sigma, Ipopt::Index,
              const Ipopt::Number* lambda, bool, Ipopt::Index, Ipopt::Index* rows,
              Ipopt::Index* cols, Ipopt::Number* values) override {
    if (values == nullptr) {
      p_->HessianStructure(rows, cols);
    } else {
      p_->HessianValues(x, sigma, lambda, values);
    }
    return true;
  }
  bool intermediate_callback(Ipopt::AlgorithmMode, Ipopt::Index iter, Ipopt::Number,
                             Ipopt::Number inf_pr, Ipopt::Number, Ipopt::Number, Ipopt::Number,
                             Ipopt::Number, Ipopt::Number, Ipopt::Number, Ipopt::Index,
                             const Ipopt::IpoptData*, Ipopt::IpoptCalculatedQuantities*) override {
    iterations_ = iter;
    last_violation_ = inf_pr;
    if (Clock::now() > deadline_) {  // 3.11.9 has no max_wall_time: stop from here
      budget_hit_ = true;
      return false;
    }
    return true;
  }
  void finalize_solution(Ipopt::SolverReturn status, Ipopt::Index n, const Ipopt::Number* x,
                         const Ipopt::Number* z_l, const Ipopt::Number* z_u, Ipopt::Index m,
                         const Ipopt::Number*, const Ipopt::Number* lambda, Ipopt::Number obj,
                         const Ipopt::IpoptData*, Ipopt::IpoptCalculatedQuantities*) override {
    status_ = status;
    cost_ = obj;
    result.z.assign(x, x + n);
    result.z_l.assign(z_l, z_l + n);
    result.z_u.assign(z_u, z_u + n);
    result.lambda.assign(lambda, lambda + m);
  }

  Iterate result;
  Ipopt::SolverReturn status_ = Ipopt::INTERNAL_ERROR;
  double cost_ = 0.0, last_violation_ = 0.0;
  int iterations_ = 0;
  bool budget_hit_ = false;

 private:
  internal::MpcProblem* p_;
  const Iterate* warm_;
  Clock::time_point deadline_;
};

}  // namespace

const char* ToString(SolveStatus s) {
  switch (s) {
    case SolveStatus::kConverged:
      return "converged";
    case SolveStatus::kAcceptable:
      return "acceptable";
    case SolveStatus::kBudgetHit:
      return "time budget hit";
    case SolveStatus::kInfeasible:
      return "infeasible";
    case SolveStatus::kFailed:
      return "failed";
  }
  return "unknown";
}

bool MpcOptions::IsValid(std::string* why) const {
  if (!params.IsValid(why)) return false;
  if (horizon < 1 || horizon > 200) {
    *why = "horizon (" + std::to_string(horizon) + ") must be in [1, 200]";
    return false;
  }
  if (!(time_budget_s > 0.0) || max_iterations < 1 || !(tolerance > 0.0)) {
    *why = "time_budget_s, max_iterations and tolerance must be > 0";
    return false;
  }
  if (!std::isfinite(yaw)) {
    *why = "yaw must be finite";
    return false;
  }
  return true;
}

class MpcController::Impl {
 public:
  MpcOptions options;
  std::shared_ptr<const geometry::MeshIndex> mesh;
  std::vector<geometry::Ellipsoid> obstacles;
  std::shared_ptr<const InformationCost> information;
  std::optional<Eigen::Vector3d> target;
  Iterate last;             // latest Ipopt iterate (for the warm start), even when it was not used
  std::vector<Input> plan;  // inputs of the last accepted solution, for the fallback
  std::vector<State> predicted;
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app;

  // Initial guess: the previous solution shifted by one stage, else hover at x0.
  Iterate WarmStart(const internal::MpcProblem& p, const State& x0) const {
    const int N = options.horizon;
    Iterate w;
    w.z.assign(static_cast<size_t>(p.n()), 0.0);
    const double hover = HoverThrust(options.params.mass, options.params.gravity);
    if (last.valid() && last.z.size() == w.z.size()) {
      auto shift = [&](const std::vector<double>& from, std::vector<double>& to, double fill) {
        to.assign(from.size(), fill);
        for (int k = 0; k <= N; ++k) {
          const int src = std::min(k + 1, N);
          for (int i = 0; i < 6; ++i)
            to[static_cast<size_t>(p.X(k) + i)] = from[static_cast<size_t>(p.X(src) + i)];
        }
        for (int k = 0; k < N; ++k) {
          const int src = std::min(k + 1, N - 1);
          for (int i = 0; i < 3; ++i)
            to[static_cast<size_t>(p.U(k) + i)] = from[static_cast<size_t>(p.U(src) + i)];
        }
      };
      shift(last.z, w.z, 0.0);
      shift(last.z_l, w.z_l, 0.0);
      shift(last.z_u, w.z_u, 0.0);
      w.lambda = last.lambda;  // multipliers: same layout per stage; shifting by block
      if (w.lambda.size() == static_cast<size_t>(p.m())) {
        const int per = (p.m() - 6 * N) / N;
        std::vector<double> l(w.lambda.size(), 0.0);
        for (int k = 0; k < N; ++k) {
          const int src = std::min(k + 1, N - 1);
          for (int i = 0; i < 6; ++i)
            l[static_cast<size_t>(6 * k + i)] = w.lambda[static_cast<size_t>(6 * src + i)];
          for (int c = 0; c < per; ++c) {
            l[static_cast<size_t>(6 * N + k * per + c)] =
                w.lambda[static_cast<size_t>(6 * N + src * per + c)];
          }
        }
        w.lambda = l;
      } else {
        w.lambda.clear();
        w.z_l.clear();
      }
    } else {
      for (int k = 0; k <= N; ++k) {
        for (int i = 0; i < 6; ++i) w.z[static_cast<size_t>(p.X(k) + i)] = i < 3 ? x0[i] : 0.0;
      }
      for (int k = 0; k < N; ++k) w.z[static_cast<size_t>(p.U(k))] = hover;
    }
    for (int i = 0; i < 6; ++i) w.z[static_cast<size_t>(p.X(0) + i)] = x0[i];
    return w;
  }

  std::vector<State> Rollout(const State& x0, const std::vector<Input>& inputs) const {
    std::vector<State> xs = {x0};
    for (const Input& u : inputs) {
      xs.push_back(Step(xs.back(), u, options.yaw, options.params.h, options.params.mass,
                        options.params.gravity));
    }
    return xs;
  }
};

MpcController::MpcController(const MpcOptions& options,
                             std::shared_ptr<const geometry::MeshIndex> mesh,
                             std::vector<geometry::Ellipsoid> obstacles)
    : impl_(std::make_unique<Impl>()) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("MPC options: " + why);
  impl_->options = options;
  impl_->mesh = std::move(mesh);
  SetObstacles(std::move(obstacles));
  impl_->app = IpoptApplicationFactory();
  Ipopt::OptionsList& o = *impl_->app->Options();
  o.SetIntegerValue("print_level", 0);
  o.SetStringValue("sb", "yes");
  o.SetNumericValue("tol", options.tolerance);
  o.SetNumericValue("acceptable_tol", 1e-3);
  o.SetIntegerValue("max_iter", options.max_iterations);
  o.SetStringValue("linear_solver", "mumps");
  o.SetStringValue("mu_strategy", "adaptive");
  if (impl_->app->Initialize() != Ipopt::Solve_Succeeded)
    throw std::runtime_error("Ipopt did not initialise");
}

MpcController::~MpcController() = default;

void MpcController::SetInformation(std::shared_ptr<const InformationCost> information) {
  impl_->information = std::move(information);
}
void MpcController::SetTarget(std::optional<Eigen::Vector3d> target) {
  if (target && !target->allFinite()) throw std::invalid_argument("MPC target is not finite");
  impl_->target = target;
}
void MpcController::SetObstacles(std::vector<geometry::Ellipsoid> obstacles) {
  for (const geometry::Ellipsoid& e : obstacles) e.Validate();
  impl_->obstacles = std::move(obstacles);
  impl_->last = {};  // the constraint layout changed
  impl_->plan.clear();
}

const std::vector<State>& MpcController::predicted_states() const { return impl_->predicted; }

Input MpcController::Solve(const State& x, MpcSummary* summary) {
  if (!x.allFinite()) {
    std::ostringstream s;
    s << x.transpose();
    throw std::invalid_argument("MPC state [" + s.str() + "] is not finite");
  }
  const MpcOptions& o = impl_->options;
  const auto start = Clock::now();
  internal::MpcProblem problem(o, impl_->mesh.get(), impl_->obstacles, impl_->information.get(),
                               impl_->target, x);
  const Iterate warm = impl_->WarmStart(problem, x);
  const bool duals = !warm.lambda.empty() && !warm.z_l.empty();
  Ipopt::OptionsList& opts = *impl_->app->Options();
  opts.SetStringValue("warm_start_init_point", duals ? "yes" : "no");
  if (duals) {
    opts.SetNumericValue("mu_init", 1e-5);
    opts.SetNumericValue("warm_start_bound_push", 1e-6);
    opts.SetNumericValue("warm_start_mult_bound_push", 1e-6);
  } else {
    opts.SetNumericValue("mu_init", 0.1);
  }
  Ipopt::SmartPtr<Adapter> adapter =
      new Adapter(&problem, &warm,
                  start + std::chrono::duration_cast<Clock::duration>(
                              std::chrono::duration<double>(o.time_budget_s)));
  Ipopt::ApplicationReturnStatus rc;
  {
    std::lock_guard<std::mutex> lock(IpoptMutex());
    rc = impl_->app->OptimizeTNLP(Ipopt::SmartPtr<Ipopt::TNLP>(GetRawPtr(adapter)));
  }
  MpcSummary s;
  s.iterations = adapter->iterations_;
  s.cost = adapter->cost_;
  s.constraint_violation = adapter->last_violation_;
  switch (rc) {
    case Ipopt::Solve_Succeeded:
      s.status = SolveStatus::kConverged;
      break;
    case Ipopt::Solved_To_Acceptable_Level:
      s.status = SolveStatus::kAcceptable;
      break;
    case Ipopt::User_Requested_Stop:
      s.status = SolveStatus::kBudgetHit;
      break;
    case Ipopt::Infeasible_Problem_Detected:
      s.status = SolveStatus::kInfeasible;
      break;
    default:
      s.status = adapter->budget_hit_ ? SolveStatus::kBudgetHit : SolveStatus::kFailed;
      break;
  }
  // Use this solve when it converged, or stopped on time at a dynamically feasible iterate.
  const bool usable =
      (s.status == SolveStatus::kConverged || s.status == SolveStatus::kAcceptable ||
       ((s.status == SolveStatus::kBudgetHit || rc == Ipopt::Maximum_Iterations_Exceeded) &&
        s.constraint_violation < 1e-4)) &&
      adapter->result.valid();
  std::vector<Input> inputs;
  if (adapter->result.valid()) impl_->last = adapter->result;  // warm start either way
  if (usable) {
    for (int k = 0; k < o.horizon; ++k) {
      const double* u = impl_->last.z.data() + problem.U(k);
      inputs.emplace_back(u[0], u[1], u[2]);
    }
    impl_->plan = inputs;
    s.message = ToString(s.status);
  } else {
    // Fallback: the last accepted plan shifted by one step (it was feasible then), else hover.
    s.fallback = true;
    if (impl_->plan.size() > 1) {
      impl_->plan.erase(impl_->plan.begin());
      inputs = impl_->plan;
      while (static_cast<int>(inputs.size()) < o.horizon) inputs.push_back(inputs.back());
      s.message = std::string(ToString(s.status)) + ": using the shifted previous plan";
    } else {
      impl_->plan.clear();
      inputs.assign(static_cast<size_t>(o.horizon),
                    Input(HoverThrust(o.params.mass, o.params.gravity), 0, 0));
      s.message = std::string(ToString(s.status)) + ": hovering";
    }
  }
  impl_->predicted = impl_->Rollout(x, inputs);
  s.solve_time_s = std::chrono::duration<double>(Clock::now() - start).count();
  if (summary) *summary = s;
  return inputs.front();
}

}  // namespace insp::mpc
