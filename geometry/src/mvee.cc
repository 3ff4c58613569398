#include "insp/geometry/mvee.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace insp::geometry {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

// Kumar–Yildirim start: for d directions, each orthogonal to the spreads found so far, the two
// extreme points along it; uniform weights on them. Their X(u) is invertible for a set that
// spans R^d, and the iteration starts close to the optimum.
VectorXd InitialWeights(const MatrixXd& x) {
  const int d = static_cast<int>(x.rows()), n = static_cast<int>(x.cols());
  std::vector<VectorXd> basis;
  std::vector<int> chosen;
  for (int k = 0; k < d; ++k) {
    // The coordinate axis least covered by the basis, made orthogonal to it.
    VectorXd best;
    double best_norm = -1.0;
    for (int a = 0; a < d; ++a) {
      VectorXd b = VectorXd::Unit(d, a);
      for (const VectorXd& e : basis) b -= e.dot(b) * e;
      if (b.norm() > best_norm) best_norm = b.norm(), best = b;
    }
    best /= best_norm;
    const VectorXd s = x.transpose() * best;
    int hi = 0, lo = 0;
    s.maxCoeff(&hi);
    s.minCoeff(&lo);
    chosen.push_back(hi);
    chosen.push_back(lo);
    VectorXd spread = x.col(hi) - x.col(lo);
    for (const VectorXd& e : basis) spread -= e.dot(spread) * e;
    if (spread.norm() > 1e-12) {
      basis.push_back(spread.normalized());
    } else {
      basis.push_back(best);
    }
  }
  std::sort(chosen.begin(), chosen.end());
  chosen.erase(std::unique(chosen.begin(), chosen.end()), chosen.end());
  VectorXd u = VectorXd::Zero(n);
  for (int i : chosen) u[i] = 1.0 / static_cast<double>(chosen.size());
  return u;
}

// ω_i = q_iᵀ X⁻¹ q_i for every column of q.
VectorXd Levels(const MatrixXd& q, const MatrixXd& x_inv) {
  return (x_inv * q).cwiseProduct(q).colwise().sum().transpose();
}

bool Invert(const MatrixXd& x, MatrixXd* x_inv) {
  Eigen::LDLT<MatrixXd> ldlt(x);
  if (ldlt.info() != Eigen::Success || !ldlt.isPositive()) return false;
  const VectorXd diag = ldlt.vectorD();
  if (diag.minCoeff() <= 1e-14 * diag.maxCoeff()) return false;
  *x_inv = ldlt.solve(MatrixXd::Identity(x.rows(), x.cols()));
  return x_inv->allFinite();
}

// Khachiyan's iteration with Todd–Yildirim away steps on the lifted points q (columns), from
// the weights *u; leaves the weights and X(u)⁻¹.
enum class KhachiyanStatus { kConverged, kMaxIterations, kSingular };
KhachiyanStatus Khachiyan(const MatrixXd& q, double tolerance, int max_iterations, VectorXd* u_io,
                          MatrixXd* x_inv_out, int* iterations) {
  VectorXd& u = *u_io;
  MatrixXd& x_inv = *x_inv_out;
  const int n = static_cast<int>(q.cols());
  const double m = static_cast<double>(q.rows());
  auto rebuild = [&]() { return Invert(q * u.asDiagonal() * q.transpose(), &x_inv); };
  if (!rebuild()) {
    u = VectorXd::Constant(n, 1.0 / n);
    if (!rebuild()) return KhachiyanStatus::kSingular;
  }
  VectorXd omega = Levels(q, x_inv);
  KhachiyanStatus status = KhachiyanStatus::kMaxIterations;
  int it = 0;
  for (; it < max_iterations; ++it) {
    int j = 0;
    const double kappa = omega.maxCoeff(&j);
    int k = -1;
    double omega_k = std::numeric_limits<double>::infinity();
    for (int i = 0; i < n; ++i) {
      if (u[i] > 0.0 && omega[i] < omega_k) omega_k = omega[i], k = i;
    }
    const double plus = kappa / m - 1.0, minus = 1.0 - omega_k / m;
    if (std::max(plus, minus) <= tolerance) {
      status = KhachiyanStatus::kConverged;
      break;
    }
    // The exact line search of log det X along e_idx − u: τ = (ω − m) / (m (ω − 1)) —
    // positive (Khachiyan's step towards the farthest point) or negative (an away step from
    // the nearest supporting point, at most dropping it).
    int idx;
    double tau;
    bool drop = false;
    if (plus >= minus) {
      idx = j;
      tau = (kappa - m) / (m * (kappa - 1.0));
    } else {
      idx = k;
      tau = (omega_k - m) / (m * (omega_k - 1.0));
      const double bound = -u[k] / (1.0 - u[k]);
      if (tau <= bound) tau = bound, drop = true;
    }
    const double w = omega[idx];
    u *= 1.0 - tau;
    u[idx] += tau;
    if (drop) u[idx] = 0.0;
    // Sherman–Morrison for X⁺ = (1 − τ) X + τ q qᵀ, and the levels with it.
    const VectorXd v = x_inv * q.col(idx);
    const double c = tau / ((1.0 - tau) + tau * w);
    x_inv = (x_inv - c * v * v.transpose()) / (1.0 - tau);
    const VectorXd g = q.transpose() * v;
    omega = (omega - c * g.cwiseProduct(g)) / (1.0 - tau);
    if ((it + 1) % 64 == 0) {  // against drift of the rank-one updates
      if (!rebuild()) return KhachiyanStatus::kSingular;
      omega = Levels(q, x_inv);
    }
  }
  *iterations = it;
  if (!rebuild()) return KhachiyanStatus::kSingular;  // X(u)⁻¹ of the final weights, exactly
  return status;
}

// Sets of up to this many points are solved whole; larger ones through the active set, which
// grows by at most kAddPerRound points a round.
constexpr int kWholeSetBelow = 128;
constexpr size_t kAddPerRound = 64;

}  // namespace

bool MveeOptions::IsValid(std::string* why) const {
  if (!(tolerance > 0.0) || !std::isfinite(tolerance)) {
    if (why) *why = "mvee tolerance must be finite and > 0";
    return false;
  }
  if (max_iterations < 1) {
    if (why) *why = "mvee max_iterations must be >= 1";
    return false;
  }
  return true;
}

MveeResult MinimumVolumeEnclosingEllipsoid(const MatrixXd& points, const MveeOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument(why);
  const int d = static_cast<int>(points.rows()), n = static_cast<int>(points.cols());
  if (d < 1 || n < 1) throw std::invalid_argument("mvee: no points");
  for (int i = 0; i < n; ++i) {
    if (!points.col(i).allFinite())
      throw std::invalid_argument("mvee: point " + std::to_string(i) + " is not finite");
  }
  MveeResult result;
  if (n < d + 1) return result;  // kDegenerate

  // Work in centred, scaled coordinates (the MVEE is affine-equivariant); undone at the end.
  const VectorXd mean = points.rowwise().mean();
  const MatrixXd centred = points.colwise() - mean;
  const double scale = centred.cwiseAbs().maxCoeff();
  if (!(scale > 0.0)) return result;
  const MatrixXd x = centred / scale;
  Eigen::ColPivHouseholderQR<MatrixXd> qr(x);
  qr.setThreshold(1e-10);
  if (qr.rank() < d) return result;

  MatrixXd q(d + 1, n);
  q.topRows(d) = x;
  q.row(d).setOnes();
  const double m = d + 1.0;

  // Active set (a core set): iterate on a subset, then check every point against the subset's
  // X(u); add those beyond the tolerance and go on. Weights outside the subset are 0, so the
  // stopping rule — max over all points ω_i ≤ (1 + ε)(d + 1) — is the same as without it.
  VectorXd u = InitialWeights(x);
  std::vector<int> active;
  if (n <= kWholeSetBelow) {
    for (int i = 0; i < n; ++i) active.push_back(i);
  } else {
    std::vector<char> in(static_cast<size_t>(n), 0);
    auto take = [&](int i) {
      if (!in[static_cast<size_t>(i)]) in[static_cast<size_t>(i)] = 1, active.push_back(i);
    };
    for (int i = 0; i < n; ++i)
      if (u[i] > 0.0) take(i);
    for (int a = 0; a < d; ++a) {
      int hi = 0, lo = 0;
      x.row(a).maxCoeff(&hi);
      x.row(a).minCoeff(&lo);
      take(hi);
      take(lo);
    }
    std::sort(active.begin(), active.end());
  }
  result.termination = MveeResult::Termination::kMaxIterations;
  int total = 0;
  MatrixXd x_inv;
  for (;;) {
    const Eigen::Index na = static_cast<Eigen::Index>(active.size());
    MatrixXd qa(d + 1, na);
    VectorXd ua(na);
    for (Eigen::Index i = 0; i < na; ++i) {
      qa.col(i) = q.col(active[static_cast<size_t>(i)]);
      ua[i] = u[active[static_cast<size_t>(i)]];
    }
    if (ua.sum() <= 0.0) ua.setConstant(1.0 / static_cast<double>(na));
    ua /= ua.sum();
    int used = 0;
    const KhachiyanStatus status =
        Khachiyan(qa, options.tolerance, options.max_iterations - total, &ua, &x_inv, &used);
    total += used;
    if (status == KhachiyanStatus::kSingular) return MveeResult{};
    u.setZero();
    for (Eigen::Index i = 0; i < na; ++i) u[active[static_cast<size_t>(i)]] = ua[i];
    if (status == KhachiyanStatus::kMaxIterations || na == n) {
      if (status == KhachiyanStatus::kConverged)
        result.termination = MveeResult::Termination::kConverged;
      break;
    }
    const VectorXd omega = Levels(q, x_inv);
    std::vector<std::pair<double, int>> beyond;
    for (int i = 0; i < n; ++i)
      if (omega[i] > (1.0 + options.tolerance) * m) beyond.emplace_back(-omega[i], i);
    if (beyond.empty()) {
      result.termination = MveeResult::Termination::kConverged;
      break;
    }
    const size_t add = std::min<size_t>(beyond.size(), kAddPerRound);
    std::partial_sort(beyond.begin(), beyond.begin() + static_cast<long>(add), beyond.end());
    for (size_t k = 0; k < add; ++k) active.push_back(beyond[k].second);
    std::sort(active.begin(), active.end());
  }
  result.iterations = total;

  // c = Σ u_i x_i, A = (Σ u_i x_i x_iᵀ − c cᵀ)⁻¹ / d, then scaled to enclose every point.
  const VectorXd c = x * u;
  const MatrixXd s = x * u.asDiagonal() * x.transpose() - c * c.transpose();
  MatrixXd a;
  if (!Invert(s * d, &a)) return MveeResult{};
  const MatrixXd y = x.colwise() - c;
  const double level = (a * y).cwiseProduct(y).colwise().sum().maxCoeff();
  a /= level;
  result.centre = mean + scale * c;
  result.shape = a / (scale * scale);
  const MatrixXd z = points.colwise() - result.centre;
  result.max_level = (result.shape * z).cwiseProduct(z).colwise().sum().maxCoeff();
  return result;
}

Ellipsoid ToEllipsoid(const MveeResult& mvee) {
  if (mvee.termination == MveeResult::Termination::kDegenerate)
    throw std::invalid_argument("mvee: a degenerate result has no ellipsoid");
  if (mvee.centre.size() != 3 || mvee.shape.rows() != 3 || mvee.shape.cols() != 3)
    throw std::invalid_argument("mvee: an ellipsoid needs a 3-D result, not " +
                                std::to_string(mvee.centre.size()) + "-D");
  Eigen::SelfAdjointEigenSolver<Mat3> eig(Mat3(mvee.shape));
  Ellipsoid e;
  e.centre = mvee.centre;
  Mat3 axes = eig.eigenvectors();
  if (axes.determinant() < 0.0) axes.col(0) = -axes.col(0);
  e.rotation = axes;
  for (int i = 0; i < 3; ++i) e.radii[i] = 1.0 / std::sqrt(eig.eigenvalues()[i]);
  return e;
}

}  // namespace insp::geometry
