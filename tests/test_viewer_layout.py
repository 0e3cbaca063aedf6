"""What the replay chooses to show, without rendering: run names, the transient window, the
camera, the plot ranges and the sweep view."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import chuteviz
from chuteviz.case import load_case
from chuteviz.viewer import app, framing, naming
from chuteviz.viewer.geometry import decade_range

SHORT = {"initial.altitude_m": 3000.0}


@pytest.fixture(scope="module")
def runs():
    pitch = chuteviz.simulate(load_case("baseline", {**SHORT, "initial.pitch_deg": 10.0,
                                                     "name": "pitch"}))
    cone = chuteviz.simulate(load_case("baseline", {**SHORT, "canopy.aero": "trim15",
                                                    "initial.pitch_deg": 10.0,
                                                    "initial.yaw_rate_deg_s": 5.0,
                                                    "name": "cone"}))
    return pitch, cone


def test_runs_are_named_by_what_differs():
    base = load_case("pitch-10")
    sweep = [dataclasses.replace(load_case("pitch-10", {"payload.mass_kg": m,
                                                       "resonance.seed": k}),
                                 name=f"payload-mass-{k:05d}")
             for k, m in enumerate((500.0, 800.0))]
    # the resonance seed differs too, but shedding is off: it changes nothing and is left out
    assert naming.run_labels(sweep) == ["mass 500 kg", "mass 800 kg"]
    forms = [base, load_case("pitch-10", equations="as-published")]
    assert naming.run_labels(forms) == ["consistent", "as-published"]   # same name twice
    assert naming.run_labels([base, load_case("coning-trim15")]) == ["pitch-10", "coning-trim15"]
    three = [load_case("pitch-10", {"canopy.trailing_distance_m": L, "wind.turbulence.seed": 2,
                                    "wind.turbulence.intensity": "light"}, equations=e)
             for L, e in ((30.0, "consistent"), (45.0, "as-published"))]
    assert naming.run_labels(three) == ["L 30 m, consistent", "L 45 m, as-published"]


def test_decade_ranges_hold_two_to_eleven_labelled_steps():
    """Rerun labels its plots at powers of ten: the range is rounded out to one, the data
    spanning at most ten of them, with a 4 % margin so the end labels are drawn."""
    for lo, hi, (a, b) in ((-7.4, 7.4, (-10, 10)), (0.0, 78.2, (0, 80)), (0.21, 0.89, (0.2, 0.9)),
                           (-27.0, 41.0, (-30, 50)), (0.0, 5800.0, (0, 6000))):
        pad = 0.04 * (b - a)
        assert decade_range(lo, hi) == pytest.approx((a - pad, b + pad), abs=1e-12)
    lo, hi = decade_range(3.0, 3.0)   # constant: a decade around it, never an empty range
    assert lo < 3.0 < hi


def test_transient_window_and_moment(runs):
    """The window starts with the motion and ends 30 s after the rates settle (rounded up to
    60-300 s); the still is the largest tilt once the 60 s trail is full, or the window's end
    for a cone."""
    pitch, cone = runs
    t0, t1 = framing.transient_window(pitch)
    assert t0 == 0.0 and t1 - t0 in framing._NICE_S
    settle = pitch.summary().settle_altitude_m
    t_settle = pitch.time_s[np.argmax(pitch.altitude_m <= settle)]
    assert t_settle + 30.0 <= t1 or t1 - t0 == framing.WINDOW_MAX_S
    at = framing.interesting_time(pitch)
    assert framing.TRAIL_S <= at <= t1
    # coning-trim15 settles into steady coning: the still is the window's end, ring complete
    trim = chuteviz.simulate(load_case("coning-trim15"))
    end = framing.transient_window(trim)[1]
    assert framing.coning_over(trim, end - framing.TRAIL_S, end) > 0.9
    assert framing.interesting_time(trim) == end
    assert framing.system_camera(trim, 20.0, 70.0).kind == "cone from above"


def test_camera_looks_at_the_cone_from_above_and_at_the_swing_side_on(runs):
    pitch, cone = runs
    cam = framing.system_camera(cone, 20.0, 70.0)
    assert cam.kind == "cone from above"
    assert cam.position[2] - cam.target[2] > 0.8 * abs(cam.position[0] - cam.target[0])
    cam = framing.system_camera(pitch, 20.0, 70.0)
    assert cam.kind == "swing plane side-on"
    # baseline pitching swings in the north-up plane (heading 0): the eye looks along east
    assert abs(cam.position[1]) < 0.05 * abs(cam.position[0])


def test_many_runs_make_a_sweep_view(runs):
    """More than four runs: one colour per run in the order of what differs, only the
    primary quantities, at most eight systems side by side in 3D, labelled by value."""
    pitch, _ = runs
    trajs = [dataclasses.replace(pitch, case=dataclasses.replace(
        pitch.case, name=f"mass-{k:05d}", payload=dataclasses.replace(
            pitch.case.payload, mass_kg=m))) for k, m in enumerate([900.0, 500.0, 700.0] * 4)]
    sc = app.scene(trajs)
    assert sc.sweep
    labels = [s.label for s, _ in sc.runs]
    assert labels[:4] == ["mass 500 kg"] * 4 and labels[-1] == "mass 900 kg"
    shown = [s for s, _ in sc.runs if s.in_3d]
    assert [s.name_3d for s in shown] == ["mass 500 kg", "mass 700 kg", "mass 900 kg"]
    assert len({s.offset_m for s in shown}) == 3
    assert all(s.plots("angles", "alpha_deg") and not s.plots("angles", "pitch_deg")
               for s, _ in sc.runs)
    assert sc.colour_key == "purple → yellow: mass 500 → 900 kg"
    assert len({s.color for s, _ in sc.runs}) == 12


def test_trail_pieces_cover_the_run_and_join():
    """The 0.5 s pieces the trails are drawn from: every sample in one, each piece starting
    where the previous ended (one line), rows padded by repeating their last sample."""
    from chuteviz.viewer.recording import SEGMENT_S, segments

    t = np.r_[np.arange(0.0, 10.0, 0.05), 10.013]   # a 20 Hz grid and an off-grid impact
    idx = segments(t)
    assert idx[0, 0] == 0 and idx[-1, -1] == len(t) - 1
    assert np.all(idx[1:, 0] == idx[:-1, -1])            # joined
    assert np.all(np.diff(idx, axis=1) >= 0)             # in order, padding repeats
    assert set(np.unique(idx)) == set(range(len(t)))     # nothing left out
    span = t[idx[:, -1]] - t[idx[:, 0]]
    assert np.all(span <= SEGMENT_S + 0.05 + 1e-12)


def test_a_gust_sweep_is_named_by_the_gust():
    """Keys inside a list of tables (the gusts) are compared one by one, as the sweep file
    names them, not as the whole list."""
    cases = [load_case("gust-25-cross", {"wind.gusts[0].magnitude_m_s": mag,
                                         "wind.gusts[0].direction_deg": d, "name": f"g-{k:05d}"})
             for k, (mag, d) in enumerate(((1.0, 0.0), (25.0, 90.0)))]
    assert naming.run_labels(cases) == ["gust 1 m/s, gust from 0°", "gust 25 m/s, gust from 90°"]
