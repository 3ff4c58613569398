#include "insp/mpc/parameters.h"

#include <cmath>

namespace insp::mpc {

bool MpcParameters::IsValid(std::string* why) const {
  auto fail = [&](const std::string& text) {
    *why = text;
    return false;
  };
  auto positive = [](double v) { return std::isfinite(v) && v > 0.0; };
  if (!positive(h)) return fail("h (" + std::to_string(h) + ") must be > 0");
  if (!positive(mass)) return fail("mass (" + std::to_string(mass) + ") must be > 0");
  if (!positive(gravity)) return fail("gravity must be > 0");
  if (!(positive(max_thrust) && max_thrust > mass * gravity)) {
    return fail("max_thrust (" + std::to_string(max_thrust) +
                ") must exceed the hover thrust m g (" + std::to_string(mass * gravity) + ")");
  }
  if (!(positive(max_tilt) && max_tilt < M_PI / 2)) return fail("max_tilt must be in (0, 90) deg");
  if (!positive(max_climb) || !positive(max_descent) || !positive(max_speed)) {
    return fail("max_climb, max_descent and max_speed must be > 0");
  }
  if (!positive(drone_radius) || !positive(activation))
    return fail("drone_radius and activation must be > 0");
  if (!(std::isfinite(d_min) && d_min >= 0.0)) return fail("d_min must be >= 0");
  if (!(std::isfinite(d_max) && d_max > d_min)) {
    return fail("d_min (" + std::to_string(d_min) + ") must be below d_max (" +
                std::to_string(d_max) + ")");
  }
  if (!(d_opt > 0.0 && d_opt < 1.0))
    return fail("d_opt (" + std::to_string(d_opt) + ") must be in (0, 1)");
  if (!(max_incidence > 0.0 && max_incidence < M_PI / 2))
    return fail("max_incidence must be in (0, 90) deg");
  if (!(sigmoid_level > 0.5 && sigmoid_level < 1.0))
    return fail("sigmoid_level must be in (0.5, 1)");
  if (!positive(occlusion_width)) return fail("occlusion_width must be > 0");
  for (double w : {w_height, w_incidence, w_occlusion, w_information, w_obstacle, w_mesh, q}) {
    if (!(std::isfinite(w) && w >= 0.0)) return fail("weights must be finite and >= 0");
  }
  if (!r_diag.allFinite() || (r_diag.array() < 0.0).any()) return fail("R must be finite and >= 0");
  return true;
}

double MpcParameters::LogitLevel() const { return std::log(sigmoid_level / (1.0 - sigmoid_level)); }

}  // namespace insp::mpc
