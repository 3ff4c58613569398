// MpcController and the Ipopt TNLP adapter (Ipopt types stay in this file).
#include "insp/mpc/controller.h"

#include <IpIpoptApplication.hpp>
#include <IpJournalist.hpp>
#include <IpTNLP.hpp>

#include <chrono>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <mutex>
#include <regex>
#include <sstream>
#include <stdexcept>

#include "problem_internal.h"
#include "solver_pool_internal.h"

namespace insp::mpc {
namespace {

using Clock = std::chrono::steady_clock;

// Primal and dual iterate kept between solves for the warm start.
struct Iterate {
  std::vector<double> z, z_l, z_u, lambda;
  bool valid() const { return !z.empty(); }
};

// One adapter per problem structure, kept across solves so that Ipopt can re-optimise it
// (ReOptimizeTNLP needs the same TNLP object) and MUMPS keeps its symbolic analysis.
class Adapter : public Ipopt::TNLP {
 public:
  explicit Adapter(internal::MpcProblem* problem) : p_(problem) {}

  // Before each solve: the warm start and the wall-clock deadline; clears the outcome.
  void Prepare(const Iterate* warm, Clock::time_point deadline) {
    warm_ = warm;
    deadline_ = deadline;
    status_ = Ipopt::INTERNAL_ERROR;
    cost_ = last_violation_ = 0.0;
    iterations_ = 0;
    budget_hit_ = false;
    result = {};
  }
  // Moves the deadline by time the solve spent waiting (MpcOptions::exclude_lock_wait).
  void ExtendDeadline(Clock::duration by) { deadline_ += by; }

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
  const Iterate* warm_ = nullptr;
  Clock::time_point deadline_;
};

class CaptureJournal : public Ipopt::Journal {
 public:
  explicit CaptureJournal(std::string* text, Ipopt::EJournalLevel level = Ipopt::J_ITERSUMMARY)
      : Journal("capture", level), text_(text) {}

 private:
  void PrintImpl(Ipopt::EJournalCategory, Ipopt::EJournalLevel, const char* str) override {
    *text_ += str;
  }
  void PrintfImpl(Ipopt::EJournalCategory, Ipopt::EJournalLevel, const char* format,
                  va_list ap) override {
    char buffer[4096];
    std::vsnprintf(buffer, sizeof buffer, format, ap);
    *text_ += buffer;
  }
  void FlushBufferImpl() override {}
  std::string* text_;
};

// Two applications: Ipopt builds its algorithm objects (barrier strategy included) on the
// first OptimizeTNLP and keeps them for ReOptimizeTNLP, so the strategies cannot be switched
// per solve on one application.
//  - cold: from hover, the adaptive barrier from μ = 0.1 (robust far from the solution);
//  - warm: from the shifted previous primal–dual iterate, a monotone barrier from μ = 1e-5
//    with small bound pushes (the adaptive strategy's quality-function oracle costs several
//    extra factorisations per iteration, most of the solve time here), re-optimised on the
//    same structure.
Ipopt::SmartPtr<Ipopt::IpoptApplication> MakeApplication(const MpcOptions& options, bool warm,
                                                         std::string* errors) {
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app = IpoptApplicationFactory();
  // Ipopt's own error reports (an exception it caught, say) land in `errors`.
  app->Jnlst()->AddJournal(new CaptureJournal(errors, Ipopt::J_ERROR));
  Ipopt::OptionsList& o = *app->Options();
  o.SetIntegerValue("print_level", 0);
  o.SetStringValue("sb", "yes");
  o.SetNumericValue("tol", options.tolerance);
  if (options.acceptable_tolerance > 0.0) {
    o.SetNumericValue("acceptable_tol", options.acceptable_tolerance);
    o.SetNumericValue("acceptable_constr_viol_tol", options.acceptable_violation);
    o.SetIntegerValue("acceptable_iter", 1);
  } else {
    o.SetIntegerValue("acceptable_iter", 0);  // never stop at "acceptable"
  }
  o.SetIntegerValue("max_iter", options.max_iterations);
  o.SetStringValue("linear_solver", "mumps");
  if (warm) {
    o.SetStringValue("mu_strategy", "monotone");
    o.SetNumericValue("mu_init", 1e-5);
    o.SetStringValue("warm_start_init_point", "yes");
    o.SetNumericValue("warm_start_bound_push", 1e-6);
    o.SetNumericValue("warm_start_mult_bound_push", 1e-6);
  } else {
    o.SetStringValue("mu_strategy", "adaptive");
    o.SetNumericValue("mu_init", 0.1);
    o.SetStringValue("warm_start_init_point", "no");
  }
  if (app->Initialize() != Ipopt::Solve_Succeeded)
    throw std::runtime_error("Ipopt did not initialise");
  return app;
}

// Collects Ipopt's output (for the derivative checker's report).

}  // namespace

namespace internal {

std::mutex& IpoptMutex() {
  static std::mutex m;
  return m;
}

int IpoptDerivativeCheck(MpcProblem* problem, const std::vector<double>& z0, std::string* log) {
  // One lock for the whole check: the application is created, run and released under it.
  const std::lock_guard<std::mutex> lock(IpoptMutex());
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app = IpoptApplicationFactory();
  app->Jnlst()->DeleteAllJournals();
  std::string text;
  app->Jnlst()->AddJournal(new CaptureJournal(&text));
  Ipopt::OptionsList& o = *app->Options();
  o.SetStringValue("derivative_test", "second-order");
  o.SetNumericValue("derivative_test_tol", 1e-4);
  o.SetNumericValue("point_perturbation_radius", 0.0);
  o.SetIntegerValue("max_iter", 0);
  o.SetStringValue("sb", "yes");
  if (app->Initialize() != Ipopt::Solve_Succeeded)
    throw std::runtime_error("Ipopt did not initialise");
  Iterate start;
  start.z = z0;
  Ipopt::SmartPtr<Adapter> adapter = new Adapter(problem);
  adapter->Prepare(&start, Clock::now() + std::chrono::seconds(60));
  app->OptimizeTNLP(Ipopt::SmartPtr<Ipopt::TNLP>(GetRawPtr(adapter)));
  app = nullptr;
  *log += text;
  if (text.find("No errors detected by derivative checker") != std::string::npos) return 0;
  std::smatch match;
  if (std::regex_search(text, match, std::regex("Derivative checker detected ([0-9]+) error")))
    return std::stoi(match[1]);
  throw std::runtime_error("Ipopt's derivative checker did not report:\n" + text);
}

}  // namespace internal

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
  if (!(time_budget_s > 0.0) || !(cold_time_budget_s > 0.0) || max_iterations < 1 ||
      !(tolerance > 0.0)) {
    *why = "time_budget_s, cold_time_budget_s, max_iterations and tolerance must be > 0";
    return false;
  }
  if (!(velocity_weight >= 0.0) || !std::isfinite(velocity_weight)) {
    *why = "velocity_weight must be finite and >= 0";
    return false;
  }
  if (!(acceptable_tolerance >= 0.0) || !(acceptable_violation > 0.0)) {
    *why = "acceptable_tolerance must be >= 0 and acceptable_violation > 0";
    return false;
  }
  if (!(mesh_margin_m >= 0.0) || !std::isfinite(mesh_margin_m)) {
    *why = "mesh_margin_m must be finite and >= 0";
    return false;
  }
  if (!std::isfinite(yaw)) {
    *why = "yaw must be finite";
    return false;
  }
  return true;
}

void MovingSphere::Validate(int horizon) const {
  if (centres.size() != static_cast<size_t>(horizon + 1))
    throw std::invalid_argument("moving sphere: " + std::to_string(centres.size()) +
                                " centres for a horizon of " + std::to_string(horizon) +
                                " stages (one per stage and now: " + std::to_string(horizon + 1) +
                                ")");
  for (size_t k = 0; k < centres.size(); ++k) {
    if (!centres[k].allFinite())
      throw std::invalid_argument("moving sphere: centre " + std::to_string(k) + " is not finite");
  }
  if (!(std::isfinite(radius) && radius > 0.0))
    throw std::invalid_argument("moving sphere: radius " + std::to_string(radius) +
                                " must be finite and > 0");
}

class MpcController::Impl {
 public:
  MpcOptions options;
  std::shared_ptr<const geometry::MeshIndex> mesh;
  std::vector<geometry::Ellipsoid> obstacles;
  std::vector<MovingSphere> movers;
  std::shared_ptr<const InformationCost> information;
  std::optional<Eigen::Vector3d> target;
  Iterate last;             // latest Ipopt iterate (for the warm start), even when it was not used
  std::vector<Input> plan;  // inputs of the last accepted solution, for the fallback
  std::vector<State> predicted;
  Ipopt::SmartPtr<Ipopt::IpoptApplication> cold, warm;  // see MakeApplication
  std::string ipopt_errors;                             // what Ipopt reported, per solve
  // The NLP and its adapter live as long as the structure (obstacles, mesh) is unchanged.
  std::unique_ptr<internal::MpcProblem> problem;
  Ipopt::SmartPtr<Adapter> adapter;
  bool warm_solved_once = false;  // `warm` holds this adapter's structure: re-optimise it
  // When solver hosts run, the problem lives in one of them and everything goes there.
  std::unique_ptr<internal::RemoteController> remote;
  double next_budget_s = 0.0;  // LimitNextBudget (0: none)

  // Initial guess: the previous iterate shifted by one stage (primal, and the bound and
  // constraint multipliers when the constraint layout is unchanged), else hover at x0.
  Iterate WarmStart(const internal::MpcProblem& p, const State& x0) const {
    const int N = options.horizon;
    Iterate w;
    // Stage k takes stage k + 1 (the last stage repeats) of a per-variable vector.
    auto shift = [&](const std::vector<double>& from) {
      std::vector<double> to(from.size(), 0.0);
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
      return to;
    };
    const auto n = static_cast<size_t>(p.n()), m = static_cast<size_t>(p.m());
    if (last.valid() && last.z.size() == n) {
      w.z = shift(last.z);
      if (last.z_l.size() == n && last.z_u.size() == n && last.lambda.size() == m) {
        w.z_l = shift(last.z_l);
        w.z_u = shift(last.z_u);
        // Constraint multipliers: the dynamics rows (6 per stage), then per_stage rows per stage.
        const int per = (p.m() - 6 * N) / N;
        w.lambda.assign(m, 0.0);
        for (int k = 0; k < N; ++k) {
          const int src = std::min(k + 1, N - 1);
          for (int i = 0; i < 6; ++i)
            w.lambda[static_cast<size_t>(6 * k + i)] =
                last.lambda[static_cast<size_t>(6 * src + i)];
          for (int c = 0; c < per; ++c) {
            w.lambda[static_cast<size_t>(6 * N + k * per + c)] =
                last.lambda[static_cast<size_t>(6 * N + src * per + c)];
          }
        }
      }
    } else {
      w.z.assign(n, 0.0);
      const double hover = HoverThrust(options.params.mass, options.params.gravity);
      for (int k = 0; k <= N; ++k) {
        for (int i = 0; i < 3; ++i) w.z[static_cast<size_t>(p.X(k) + i)] = x0[i];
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
  for (const geometry::Ellipsoid& e : obstacles) e.Validate();
  impl_->remote = internal::RemoteController::CreateIfHosted(options, mesh, obstacles);
  if (impl_->remote) return;
  impl_->mesh = std::move(mesh);
  SetObstacles(std::move(obstacles));
  std::lock_guard<std::mutex> lock(internal::IpoptMutex());
  impl_->cold = MakeApplication(options, /*warm=*/false, &impl_->ipopt_errors);
  impl_->warm = MakeApplication(options, /*warm=*/true, &impl_->ipopt_errors);
}

MpcController::~MpcController() {
  if (impl_->remote) return;
  std::lock_guard<std::mutex> lock(internal::IpoptMutex());
  impl_->cold = nullptr;
  impl_->warm = nullptr;
  impl_->adapter = nullptr;
}

void MpcController::SetInformation(std::shared_ptr<const InformationCost> information) {
  if (impl_->remote) return impl_->remote->SetInformation(std::move(information));
  impl_->information = std::move(information);
}
void MpcController::SetTarget(std::optional<Eigen::Vector3d> target) {
  if (target && !target->allFinite()) throw std::invalid_argument("MPC target is not finite");
  if (impl_->remote) return impl_->remote->SetTarget(target);
  impl_->target = target;
}
void MpcController::SetObstacles(std::vector<geometry::Ellipsoid> obstacles) {
  if (impl_->remote) return impl_->remote->SetObstacles(std::move(obstacles));
  for (const geometry::Ellipsoid& e : obstacles) e.Validate();
  // The constraint layout changes: keep the primal iterate and the bound multipliers, and
  // carry each stage's constraint multipliers over by obstacle (0 for a new one), so that
  // the next solve is still warm.
  Iterate& last = impl_->last;
  const int N = impl_->options.horizon;
  // Moving spheres, mesh clearance, speed.
  const int extra = static_cast<int>(impl_->movers.size()) + (impl_->mesh ? 1 : 0) + 1;
  const auto old_n = static_cast<int>(impl_->obstacles.size());
  const auto new_n = static_cast<int>(obstacles.size());
  if (last.lambda.size() == static_cast<size_t>(6 * N + N * (old_n + extra))) {
    std::vector<double> lambda(static_cast<size_t>(6 * N + N * (new_n + extra)), 0.0);
    std::copy(last.lambda.begin(), last.lambda.begin() + 6 * N, lambda.begin());
    for (int k = 0; k < N; ++k) {
      const double* from = last.lambda.data() + 6 * N + k * (old_n + extra);
      double* to = lambda.data() + 6 * N + k * (new_n + extra);
      for (int j = 0; j < new_n; ++j) {
        for (int i = 0; i < old_n; ++i) {
          if (obstacles[static_cast<size_t>(j)].SameShapeAs(
                  impl_->obstacles[static_cast<size_t>(i)])) {
            to[j] = from[i];
            break;
          }
        }
      }
      for (int e = 0; e < extra; ++e) to[new_n + e] = from[old_n + e];
    }
    last.lambda = std::move(lambda);
  } else {
    last.lambda.clear();
  }
  impl_->obstacles = std::move(obstacles);
  impl_->plan.clear();  // the fallback plan was verified against the old obstacles only
  impl_->adapter = nullptr;
  impl_->problem.reset();
  impl_->warm_solved_once = false;
}

void MpcController::SetMovingSpheres(std::vector<MovingSphere> spheres) {
  for (const MovingSphere& m : spheres) m.Validate(impl_->options.horizon);
  if (impl_->remote) return impl_->remote->SetMovingSpheres(std::move(spheres));
  if (spheres.size() == impl_->movers.size()) {  // the same structure: only the centres move
    if (impl_->problem) impl_->problem->MoveSpheres(spheres);
    impl_->movers = std::move(spheres);
    return;
  }
  impl_->movers = std::move(spheres);
  impl_->last.lambda.clear();  // another layout: the primal iterate stays warm
  impl_->adapter = nullptr;
  impl_->problem.reset();
  impl_->warm_solved_once = false;
}

const std::vector<State>& MpcController::predicted_states() const { return impl_->predicted; }

void MpcController::LimitNextBudget(double seconds) {
  if (!(seconds > 0.0) || !std::isfinite(seconds))
    throw std::invalid_argument("MPC budget must be finite and > 0");
  impl_->next_budget_s = std::min(seconds, impl_->options.time_budget_s);
}

Input MpcController::Solve(const State& x, MpcSummary* summary) {
  if (!x.allFinite()) {
    std::ostringstream s;
    s << x.transpose();
    throw std::invalid_argument("MPC state [" + s.str() + "] is not finite");
  }
  if (impl_->remote) return impl_->remote->Solve(x, summary, &impl_->predicted);
  const MpcOptions& o = impl_->options;
  const auto start = Clock::now();
  if (!impl_->problem) {
    impl_->problem = std::make_unique<internal::MpcProblem>(o, impl_->mesh.get(), impl_->obstacles,
                                                            impl_->information.get(), impl_->target,
                                                            x, impl_->movers);
    impl_->adapter = new Adapter(impl_->problem.get());
    impl_->warm_solved_once = false;
  }
  internal::MpcProblem& problem = *impl_->problem;
  problem.Reset(x, impl_->target, impl_->information.get());
  const Iterate warm = impl_->WarmStart(problem, x);
  const bool duals = !warm.lambda.empty() && !warm.z_l.empty();
  Adapter* adapter = GetRawPtr(impl_->adapter);
  const double budget = !impl_->last.valid()         ? o.cold_time_budget_s
                        : impl_->next_budget_s > 0.0 ? impl_->next_budget_s
                                                     : o.time_budget_s;
  impl_->next_budget_s = 0.0;
  adapter->Prepare(&warm, start + std::chrono::duration_cast<Clock::duration>(
                                      std::chrono::duration<double>(budget)));
  Ipopt::ApplicationReturnStatus rc;
  impl_->ipopt_errors.clear();
  Clock::duration waited{0};
  {
    const auto asked = Clock::now();
    std::lock_guard<std::mutex> lock(internal::IpoptMutex());
    if (o.exclude_lock_wait) {
      waited = Clock::now() - asked;
      adapter->ExtendDeadline(waited);
    }
    const Ipopt::SmartPtr<Ipopt::TNLP> tnlp(adapter);
    if (!duals) {
      rc = impl_->cold->OptimizeTNLP(tnlp);
    } else if (impl_->warm_solved_once) {
      rc = impl_->warm->ReOptimizeTNLP(tnlp);
      // Should Ipopt ever refuse the re-optimisation, start it afresh next time.
      if (rc == Ipopt::Unrecoverable_Exception) impl_->warm_solved_once = false;
    } else {
      impl_->warm->Options()->SetStringValue("warm_start_same_structure", "no");
      rc = impl_->warm->OptimizeTNLP(tnlp);
      impl_->warm->Options()->SetStringValue("warm_start_same_structure", "yes");
      // Re-optimise from now on only once Ipopt has built its augmented system. A solve that
      // stopped at iteration 0 (its budget spent waiting for the lock while another session
      // solved) has not, and 3.11.9 then throws INVALID_WARMSTART on every ReOptimizeTNLP.
      impl_->warm_solved_once = adapter->iterations_ >= 1;
    }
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
        s.constraint_violation <= o.acceptable_violation)) &&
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
    // Fallback: the last accepted plan shifted by one step (it was feasible then), else brake.
    s.fallback = true;
    if (impl_->plan.size() > 1) {
      impl_->plan.erase(impl_->plan.begin());
      inputs = impl_->plan;
      while (static_cast<int>(inputs.size()) < o.horizon) inputs.push_back(inputs.back());
      s.message = std::string(ToString(s.status)) + ": using the shifted previous plan";
    } else {
      impl_->plan.clear();
      inputs = BrakingInputs(x, o.horizon, o.yaw, o.params.h, o.params.mass, o.params.gravity,
                             o.params.max_thrust, o.params.max_tilt);
      s.message = std::string(ToString(s.status)) + ": braking";
    }
    if (s.status == SolveStatus::kFailed) {  // which failure, for the log
      s.message += " (Ipopt status " + std::to_string(static_cast<int>(rc));
      if (!impl_->ipopt_errors.empty()) s.message += ": " + impl_->ipopt_errors;
      s.message += ")";
    }
  }
  impl_->predicted = impl_->Rollout(x, inputs);
  s.solve_time_s = std::chrono::duration<double>(Clock::now() - start - waited).count();
  if (summary) *summary = s;
  return inputs.front();
}

}  // namespace insp::mpc
