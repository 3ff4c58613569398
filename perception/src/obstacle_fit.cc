#include "insp/perception/obstacle_fit.h"

#include <Eigen/Eigenvalues>
#include <cmath>
#include <stdexcept>

namespace insp::perception {

using geometry::Mat3;
using geometry::Vec3;

bool ObstacleFitOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& text) {
    if (why) *why = text;
    return false;
  };
  if (!(min_radius_m > 0.0) || !std::isfinite(min_radius_m))
    return fail("min_radius_m must be finite and > 0");
  if (!(inflation_m >= 0.0) || !std::isfinite(inflation_m))
    return fail("inflation_m must be finite and >= 0");
  return mvee.IsValid(why);
}

ObstacleFit FitObstacleEllipsoid(const std::vector<Vec3>& points,
                                 const ObstacleFitOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("obstacle fit options: " + why);
  if (points.empty()) throw std::invalid_argument("obstacle fit: no points");
  Vec3 mean = Vec3::Zero();
  for (size_t i = 0; i < points.size(); ++i) {
    if (!geometry::IsFinite(points[i]))
      throw std::invalid_argument("obstacle fit: point " + std::to_string(i) + " " +
                                  geometry::ToString(points[i]) + " is not finite");
    mean += points[i];
  }
  mean /= static_cast<double>(points.size());
  Mat3 scatter = Mat3::Zero();
  for (const Vec3& p : points) scatter += (p - mean) * (p - mean).transpose();
  const Eigen::SelfAdjointEigenSolver<Mat3> pca(scatter);

  // Where the cluster is thinner than min_radius_m along a principal axis (a surface seen from
  // one side, a pole, a single voxel), two points at ± min_radius_m from the mean along it make
  // the set full-dimensional: the MVEE then exists and is at least that thick.
  Eigen::MatrixXd x(3, static_cast<Eigen::Index>(points.size() + 6));
  Eigen::Index n = 0;
  for (const Vec3& p : points) x.col(n++) = p;
  for (int a = 0; a < 3; ++a) {
    const Vec3 axis = pca.eigenvectors().col(a);
    double half = 0.0;
    for (const Vec3& p : points) half = std::max(half, std::abs(axis.dot(p - mean)));
    if (half >= options.min_radius_m) continue;
    x.col(n++) = mean + options.min_radius_m * axis;
    x.col(n++) = mean - options.min_radius_m * axis;
  }
  const geometry::MveeResult mvee =
      geometry::MinimumVolumeEnclosingEllipsoid(x.leftCols(n), options.mvee);
  ObstacleFit fit;
  fit.termination = mvee.termination;
  fit.iterations = mvee.iterations;
  if (mvee.termination == geometry::MveeResult::Termination::kDegenerate) {
    // Not reachable for finite input after the thickening above; the bounding ball is the
    // conservative answer should rounding ever get here.
    double r = options.min_radius_m;
    for (const Vec3& p : points) r = std::max(r, (p - mean).norm());
    fit.core.centre = mean;
    fit.core.radii = Vec3::Constant(r);
  } else {
    fit.core = geometry::ToEllipsoid(mvee);
    // Longer semi-axes only grow the solid (same centre and axes): it still encloses.
    fit.core.radii = fit.core.radii.cwiseMax(options.min_radius_m);
  }
  fit.inflated = fit.core.Inflated(options.inflation_m);
  return fit;
}

}  // namespace insp::perception
