#include "insp/mission/fleet_traffic.h"

#include <algorithm>
#include <cmath>

namespace insp::mission {

FleetTraffic::FleetTraffic(std::vector<Vec3> pads, double h, int horizon)
    : pads_(std::move(pads)), h_(h), horizon_(horizon), drones_(pads_.size()) {}

void FleetTraffic::OnPad(int d, double until) {
  std::lock_guard<std::mutex> lock(mutex_);
  Drone& me = drones_[static_cast<size_t>(d)];
  me.time = until;
  me.flying = false;
  me.removed = false;
  me.recent.clear();
  changed_.notify_all();
}

void FleetTraffic::Remove(int d) {
  std::lock_guard<std::mutex> lock(mutex_);
  Drone& me = drones_[static_cast<size_t>(d)];
  me.time = kForever;  // never waited for
  me.flying = false;
  me.removed = true;
  me.recent.clear();
  me.predicted.clear();
  changed_.notify_all();
}

// Everyone has reached t, and the flying drones before d have flown it: d sees their
// predictions from t.
bool FleetTraffic::Ready(int d, double t) const {
  for (size_t j = 0; j < drones_.size(); ++j) {
    if (static_cast<int>(j) == d) continue;
    const Drone& o = drones_[j];
    if (o.time < t - 0.5 * h_) return false;
    if (static_cast<int>(j) < d && o.flying && o.predicted_at < t - 0.5 * h_) return false;
  }
  return true;
}

bool FleetTraffic::Turn(int d, double t, double radius, std::chrono::duration<double> wait,
                        std::vector<mpc::MovingSphere>* spheres, std::vector<int>* blocking) {
  std::unique_lock<std::mutex> lock(mutex_);
  drones_[static_cast<size_t>(d)].time = t;  // d has reached t
  changed_.notify_all();
  if (!changed_.wait_for(lock, wait, [&] { return Ready(d, t); })) {
    if (blocking != nullptr) {
      blocking->clear();
      for (size_t j = 0; j < drones_.size(); ++j) {
        const Drone& o = drones_[j];
        if (static_cast<int>(j) != d &&
            (o.time < t - 0.5 * h_ ||
             (static_cast<int>(j) < d && o.flying && o.predicted_at < t - 0.5 * h_)))
          blocking->push_back(static_cast<int>(j));
      }
    }
    return false;
  }
  spheres->clear();
  for (size_t j = 0; j < drones_.size(); ++j) {
    if (static_cast<int>(j) == d) continue;
    const Drone& o = drones_[j];
    if (o.removed) continue;
    mpc::MovingSphere s;
    s.radius = radius;
    if (!o.flying) {
      s.centres.assign(static_cast<size_t>(horizon_ + 1), pads_[j]);
    } else if (static_cast<int>(j) < d && o.predicted.empty()) {  // no solve yet: where it is
      s.centres.assign(static_cast<size_t>(horizon_ + 1), o.recent.back().second);
    } else if (static_cast<int>(j) < d) {
      // Its stage i is at predicted_at + i h: d's stage k (at t + k h) is its stage
      // (t + k h − predicted_at) / h, held at its ends.
      const int last = static_cast<int>(o.predicted.size()) - 1;
      for (int k = 0; k <= horizon_; ++k) {
        const int i =
            std::clamp(static_cast<int>(std::lround((t + k * h_ - o.predicted_at) / h_)), 0, last);
        s.centres.push_back(o.predicted[static_cast<size_t>(i)].head<3>());
      }
    } else {
      continue;  // after d in the priority: it yields to d
    }
    spheres->push_back(std::move(s));
  }
  return true;
}

void FleetTraffic::Flew(int d, double t, const mpc::State& state,
                        std::vector<mpc::State> predicted) {
  std::lock_guard<std::mutex> lock(mutex_);
  Drone& me = drones_[static_cast<size_t>(d)];
  const Vec3 p = state.head<3>();
  for (size_t j = 0; j < drones_.size(); ++j) {
    if (static_cast<int>(j) == d) continue;
    const Drone& o = drones_[j];
    if (o.removed) continue;
    if (!o.flying) {
      if (o.time >= t - 0.5 * h_)
        min_separation_ = std::min(min_separation_, (p - pads_[j]).norm());
      continue;
    }
    for (const auto& [time, q] : o.recent)
      if (std::abs(time - t) < 0.25 * h_)
        min_separation_ = std::min(min_separation_, (p - q).norm());
  }
  me.flying = true;
  me.removed = false;
  me.time = std::max(me.time, t);
  me.predicted_at = t;
  me.predicted = std::move(predicted);
  me.recent.emplace_back(t, p);
  while (me.recent.size() > 4) me.recent.pop_front();
  changed_.notify_all();
}

double FleetTraffic::min_separation() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return min_separation_;
}

FleetTraffic::View FleetTraffic::Where(int d) const {
  std::lock_guard<std::mutex> lock(mutex_);
  const Drone& me = drones_[static_cast<size_t>(d)];
  View v;
  v.known = !me.removed;
  v.flying = me.flying && !me.recent.empty();
  v.position = v.flying ? me.recent.back().second : pads_[static_cast<size_t>(d)];
  if (v.flying)
    for (const mpc::State& x : me.predicted) v.predicted.push_back(x.head<3>());
  return v;
}

double FleetTraffic::time(int d) const {
  std::lock_guard<std::mutex> lock(mutex_);
  const Drone& me = drones_[static_cast<size_t>(d)];
  return me.removed ? -kForever : me.time;
}

FleetCoverage CoverageOf(const std::vector<double>& triangle_areas, const std::vector<int>& m_gp,
                         const std::vector<char>& covered, const std::vector<char>& infeasible) {
  double area = 0.0, seen = 0.0, feasible_area = 0.0, feasible_seen = 0.0;
  for (int t : m_gp) {
    const double a = triangle_areas[static_cast<size_t>(t)];
    const bool c = covered[static_cast<size_t>(t)] != 0;
    area += a;
    seen += c ? a : 0.0;
    if (c || !infeasible[static_cast<size_t>(t)]) feasible_area += a, feasible_seen += c ? a : 0.0;
  }
  FleetCoverage out;
  out.gp_pct = area > 0.0 ? 100.0 * seen / area : 100.0;
  out.feasible_pct = feasible_area > 0.0 ? 100.0 * feasible_seen / feasible_area : 100.0;
  return out;
}

}  // namespace insp::mission
