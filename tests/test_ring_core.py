"""The ring's linking number is counted on a polygon inscribed in the core; the
linking proof (docs/ring-certificate.md) holds only while every core point lies
within min(finger radius, tube radius) of that polygon. ``core_sides`` must
give enough sides for any ring size, checked against the sagitta by hand."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from cageopt.enclosure import polygon_linking_numbers
from cageopt.objects import Torus
from cageopt.placement import core_sides


@settings(max_examples=200, deadline=None)
@given(core=st.floats(0.01, 5.0), tube=st.floats(1e-4, 0.05), finger=st.floats(1e-4, 0.02))
def test_the_core_polygon_is_within_half_the_thinner_radius(core, tube, finger):
    assume(tube < core)
    ring = Torus(2 * core + tube, 2 * core - tube)  # core radius ``core``, tube diameter tube
    sides = core_sides(ring, finger)
    sagitta = ring.core_radius * (1.0 - math.cos(math.pi / sides))  # by hand, not the code's
    assert sagitta < 0.5 * min(finger, 0.5 * tube)
    assert sides >= 256


def test_a_finger_through_the_sliver_between_chord_and_arc_is_counted():
    # A 2 m ring: the 256-gon's chords lie up to 1.5e-4 m inside the circle. A
    # loop through the middle of that sliver passes through the true core's disk
    # (linked once) but misses the 256-gon; with a 1e-5 m finger the proof needs
    # the finer polygon, which counts it.
    ring = Torus(4.001, 3.999)
    radius = ring.core_radius
    sagitta = radius * (1.0 - math.cos(math.pi / 256))
    r = radius - 0.5 * sagitta
    p = np.array([r * math.cos(math.pi / 256), r * math.sin(math.pi / 256)])
    loop = np.array([[p[0], p[1], -1.0], [p[0], p[1], 1.0], [3 * radius, 0.0, 1.0],
                     [3 * radius, 0.0, -1.0]])
    centre, frame = np.zeros((1, 3)), np.eye(3)
    assert polygon_linking_numbers(loop, centre, frame, radius, 256)[0] == 0
    sides = core_sides(ring, 1e-5)
    assert abs(polygon_linking_numbers(loop, centre, frame, radius, sides)[0]) == 1
