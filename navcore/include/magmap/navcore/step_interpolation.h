// The output stage that spreads each step over its duration.
#pragma once

#include <vector>

#include "magmap/navcore/navigator.h"

namespace magmap {

// The walker between two steps. The filter moves the position at step
// events only (PdrFilter::PropagateStep at the detection, which comes at
// the end of the step), so between them its position holds while the
// walker moves on: a staircase whose along-track error averages half a
// step (0.35 m at 0.7 m steps, more than the whole error of a good map
// match; the demo walk matched against the truth field as its map: 0.35 m
// mean as a staircase, 0.20 m interpolated). This moves each epoch before
// a step by its share of that step's displacement,
//   p_out(t) = p(t) + f(t) d_k,   f(t) = (t - (t_k - D_k)) / D_k  in [0, 1),
// for t_k - D_k < t < t_k, d_k the step's increment (its epoch's position
// minus the epoch before), D_k its duration: the interval since the
// previous step when at most `max_step_duration_s` (the step detector's
// longest interval), else the next interval (a first step after a stand),
// else `default_step_duration_s`. The step epochs themselves, the
// positions between the steps' durations (standing) and every other change
// of the filter's position (a GNSS fix) are kept; lat/lon move by the same
// share of the step's change. It looks one step ahead (at most
// max_step_duration_s): an output stage for a trajectory that is written
// or judged, not for the filter's own state. MatchToMap takes the
// navigator's points as they are (its motion model moves at the steps).
void InterpolateBetweenSteps(std::vector<TrajectoryPoint>* points, double max_step_duration_s = 1.5,
                             double default_step_duration_s = 0.55);

}  // namespace magmap
