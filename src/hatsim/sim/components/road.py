"""The road under the truck: which sample it is on, its elevation, the step's grade and target.

The route's elevation is its single source (:class:`hatsim.road.Route`); while moving, the
step's grade is the mean slope of the elevation over the step ahead, VECTO's
theta = atan(dz/ds); at rest, the grade of the sample.
"""

from __future__ import annotations

import math

import numpy as np

from hatsim.sim.compiled import inline, interp1


@inline
def seg_index(s, sg):
    """Index i of the route sample with sg[i] <= s < sg[i+1] (clamped to the first)."""
    i = np.searchsorted(sg, s, side="right") - 1
    return i if i > 0 else 0


@inline
def locate(road, st, sv):
    """Fill the step record with where the truck is: sample, elevation, target, and the
    sample's grade (:func:`step_grade` then takes the grade over the step ahead)."""
    s = st.vehicle.distance_m
    i = seg_index(s, road.distance_m)
    sv.seg = i
    sv.elevation_m = interp1(s, road.distance_m, road.elevation_m)
    sv.grade = road.grade[i]
    sv.slope_rad = math.atan(sv.grade)
    sv.target_mps = road.target_mps[i]


@inline
def step_grade(road, st, sv, ds_look):
    """The step's grade: the elevation's mean slope over the ``ds_look`` [m] the step is
    predicted to cover at the current speed (the sample's grade is kept for a step that
    does not move, and at the end of the road)."""
    s = st.vehicle.distance_m
    sg = road.distance_m
    if ds_look > 1e-3 and s + ds_look <= sg[sg.size - 1]:
        sv.grade = (interp1(s + ds_look, sg, road.elevation_m) - sv.elevation_m) / ds_look
        sv.slope_rad = math.atan(sv.grade)
