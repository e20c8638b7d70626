// InterpolateBetweenSteps (step_interpolation.h): the output stage that spreads each
// step's displacement over the step's duration, so that a written or judged
// trajectory follows the walker between the filter's step events.
#include <cstddef>
#include <vector>

#include "magmap/navcore/step_interpolation.h"

namespace magmap {

void InterpolateBetweenSteps(std::vector<TrajectoryPoint>* points, double max_step_duration_s,
                             double default_step_duration_s) {
  std::vector<TrajectoryPoint>& p = *points;
  std::vector<std::size_t> steps;
  for (std::size_t i = 1; i < p.size(); ++i)
    if (p[i].step) steps.push_back(i);
  for (std::size_t s = 0; s < steps.size(); ++s) {
    const std::size_t k = steps[s];
    const double t_k = p[k].t_s;
    const double before = s > 0 ? t_k - p[steps[s - 1]].t_s : -1.0;
    const double after = s + 1 < steps.size() ? p[steps[s + 1]].t_s - t_k : -1.0;
    const double dur = before > 0.0 && before <= max_step_duration_s ? before
                       : after > 0.0 && after <= max_step_duration_s ? after
                                                                      : default_step_duration_s;
    const double t0 = t_k - dur;
    // The step's increment: its epoch against the one before (read before
    // that one is moved: the loop below only moves epochs before k).
    const TrajectoryPoint& a = p[k - 1];
    const TrajectoryPoint& b = p[k];
    const double de = b.east_m - a.east_m, dn = b.north_m - a.north_m;
    const double dlat = b.lat_deg - a.lat_deg, dlon = b.lon_deg - a.lon_deg;
    const std::size_t first = s > 0 ? steps[s - 1] + 1 : 0;
    for (std::size_t j = k; j-- > first;) {
      if (!(p[j].t_s > t0)) break;
      const double f = (p[j].t_s - t0) / dur;
      p[j].east_m += f * de;
      p[j].north_m += f * dn;
      p[j].lat_deg += f * dlat;
      p[j].lon_deg += f * dlon;
    }
  }
}

}  // namespace magmap
