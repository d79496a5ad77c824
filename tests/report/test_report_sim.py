"""The report's section "Flown in simulation" (issue 16, part 5): its numbers against a flight made here
without the report's code, and against the flown states; and the one-line note without rotorpy.

The flights are of a small 4-waypoint plan (about 6-7 s each, about 1 s of computing each).
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
import tofly
from cases import PAPER
from tofly.report import FIGURES, fly_plans, plan_methods, write_report
from tofly.report.simulation import NOT_ASKED

SMALL = np.array([[0.0, 0.0, 10.0], [10.0, 0.0, 10.0], [10.0, 8.0, 10.0], [0.0, 8.0, 12.0]])
ROTORPY_G = (0.0, 0.0, -9.81)
#: The Crazyflie's thrust per mass, m/s², from rotorpy 3.0.0's crazyflie_params (4 × k_eta × ω_max² / m),
#: written out here rather than taken from tofly.sim.
CF_THRUST_ACCEL = 4 * 2.3e-08 * 2500.0**2 / 0.03
#: What the section should fly, as docs/benchmarks.md ("Flown in simulation") gives it: minimum snap at
#: 0.75 of the thrust, and tofly within tilt 50°, thrust rate 15 m/s³, hover ends and a predicted tracking
#: error of 0.45 m at 0.85 (the model is the measured data of tofly.sim.tracking_model, taken as it is).
MINSNAP_MARGIN = 0.75
LIMITS = dict(max_tilt=50.0, max_thrust_rate=15.0, hover_ends=True, max_tracking_error=0.45)
LIMITED_MARGIN = 0.85


@pytest.fixture(scope="module")
def plans():
    return plan_methods(SMALL, **PAPER, switching_points=(1, 4))


@pytest.fixture(scope="module")
def flown():
    pytest.importorskip("rotorpy", reason="rotorpy is the optional extra tofly[sim]")
    return fly_plans(SMALL, PAPER["gravity"])


def _reference(traj, t: np.ndarray) -> np.ndarray:
    """The plan's own positions at the flown times; after its end the final waypoint (every plan here ends
    at rest, so the held reference is that point)."""
    inside = np.clip(t, 0.0, traj.duration)
    return traj.sample(inside).position


def test_the_section_matches_an_independent_flight_and_the_flown_states(plans, flown, tmp_path):
    from rotorpy.vehicles.crazyflie_params import quad_params
    from tofly.minsnap import min_snap_plan
    from tofly.sim import track, tracking_model

    assert flown.flown, flown.note
    summary = write_report(plans, tmp_path / "rep", flown=flown)
    assert json.loads((tmp_path / "rep" / "summary.json").read_text(encoding="utf-8")) == summary
    assert {p.name for p in (tmp_path / "rep").iterdir()} == {"report.md", "summary.json", *FIGURES}
    s = summary["flown_in_simulation"]
    assert s["flown"] and s["note"] == "" and s["vehicle"] == "crazyflie"
    assert s["gravity_m_s2"] == list(ROTORPY_G)  # the vehicle's gravity, not the report's 9.8

    # 1. An independent re-plan and re-flight, from the figures written out above (not from tofly.sim's
    # tables): the same plans and the same seeded flight, so the numbers agree to rounding. The plans are
    # deterministic (a fixed linear algebra on the same data), and so is rotorpy's solve_ivp; 1e-9 relative
    # on the times and 1e-9 m on the errors leave room only for a reordering of float sums.
    ms = min_snap_plan(SMALL, accel_max=MINSNAP_MARGIN * CF_THRUST_ACCEL, gravity=ROTORPY_G)[0]
    model = tracking_model("crazyflie")
    limits = tofly.Limits(accel_max=LIMITED_MARGIN * CF_THRUST_ACCEL, tracking=model, **LIMITS)
    lim = tofly.plan(SMALL, limits=limits, gravity=ROTORPY_G)
    for key, traj in (("minsnap", ms), ("limited", lim)):
        row = s["flights"][key]
        again = track(traj, "crazyflie")
        assert row["flight_time_s"] == pytest.approx(traj.duration, rel=1e-9), key
        margin = MINSNAP_MARGIN if key == "minsnap" else LIMITED_MARGIN
        assert row["accel_max_m_s2"] == pytest.approx(margin * CF_THRUST_ACCEL, rel=1e-12), key
        assert row["max_error_m"] == pytest.approx(again.max_error, abs=1e-9), key
        assert row["rms_error_m"] == pytest.approx(again.rms_error, abs=1e-9), key
        assert row["saturation"] == again.saturation, key
        assert row["trackable"] == (again.max_error <= 0.5 and again.saturation <= 0.05 and again.completed)
    assert s["flights"]["limited"]["limits"]["max_tilt"] == 50.0
    assert s["flights"]["limited"]["limits"]["max_tracking_error"] == 0.45
    faster = (1 - lim.duration / ms.duration) * 100
    assert s["limited_faster_percent"] == pytest.approx(faster, rel=1e-9)
    assert s["target_met"] == (
        s["flights"]["minsnap"]["trackable"] and s["flights"]["limited"]["trackable"] and faster >= 10.0
    )

    # 2. Against the flown states: the error recomputed from the flown positions and the plans' own
    # samples (not the adapter's reference), and the saturation from the commanded rotor speeds and
    # rotorpy's own rotor range. The reference positions agree to rounding (~1e-12 m).
    for key in ("minsnap", "limited"):
        f = flown.flight(key)
        r = f.result
        err = np.linalg.norm(r.position - _reference(f.trajectory, r.time), axis=1)
        assert s["flights"][key]["max_error_m"] == pytest.approx(float(err.max()), abs=1e-9), key
        assert s["flights"][key]["rms_error_m"] == pytest.approx(math.sqrt(np.mean(err**2)), abs=1e-9), key
        cmd = r.commanded_rotor_speeds
        lo, hi = quad_params["rotor_speed_min"], quad_params["rotor_speed_max"]
        assert s["flights"][key]["saturation"] == np.mean(np.any((cmd >= hi) | (cmd <= lo), axis=1)), key
        assert r.time[-1] == pytest.approx(f.trajectory.duration + 1.0, abs=0.011)  # 1 s of settle, 100 Hz

    # 3. The limited plan is within the limits, on dense samples. Its thrust is piecewise linear, so a chord
    # |Δu| / Δt never exceeds the steepest ramp: the thrust rate holds on samples if it holds at all; the
    # tilt is read at the samples (1e-6 relative: the verifier's own tolerance is tighter).
    t = np.linspace(0.0, lim.duration, 20_001)
    u = flown.flight("limited").trajectory.sample(t).thrust
    assert np.degrees(np.max(np.arctan2(np.hypot(u[:, 0], u[:, 1]), u[:, 2]))) <= 50.0 * (1 + 1e-6)
    assert np.max(np.linalg.norm(np.diff(u, axis=0), axis=1) / np.diff(t)) <= 15.0 * (1 + 1e-6)

    # 4. report.md shows those numbers, side by side, in its own section before the figures.
    md = (tmp_path / "rep" / "report.md").read_text(encoding="utf-8")
    sec = md[md.index("## Flown in simulation") : md.index("## Figures")]
    for key in ("minsnap", "limited"):
        row = s["flights"][key]
        cells = (
            f"| {row['flight_time_s']:.2f} | {row['max_error_m']:.3f} | {row['rms_error_m']:.3f} | "
            f"{100 * row['saturation']:.1f} % |"
        )
        assert cells in sec, (key, cells)
    assert f"{abs(faster):.1f} % {'faster' if faster >= 0 else 'slower'}" in sec


def test_a_report_without_a_flight_says_so(plans, tmp_path):
    summary = write_report(plans, tmp_path / "rep")
    assert summary["flown_in_simulation"] == {"flown": False, "note": NOT_ASKED}
    md = (tmp_path / "rep" / "report.md").read_text(encoding="utf-8")
    assert f"## Flown in simulation\n\n{NOT_ASKED}\n\n## Figures" in md


def test_not_flown_in_another_frame_or_beyond_the_longest_flight():
    # Gravity along +z (an NED frame): the waypoints are not in rotorpy's z-up world.
    down = fly_plans(SMALL, (0.0, 0.0, 9.8))
    assert not down.flown and down.flights == () and "rotorpy flies z up" in down.note
    pytest.importorskip("rotorpy", reason="rotorpy is the optional extra tofly[sim]")
    short = fly_plans(SMALL, PAPER["gravity"], max_flight=1.0)  # each plan lasts 6-7 s
    assert not short.flown and "more than the 1 s the report flies" in short.note


BLOCKED = """
import json, sys
class Block:
    def find_spec(self, name, path=None, target=None):
        if name == "rotorpy" or name.startswith("rotorpy."):
            raise ImportError(f"No module named {name!r} (blocked by the test)")
sys.meta_path.insert(0, Block())
try:
    import rotorpy  # noqa: F401
except ImportError:
    pass
else:
    raise SystemExit("the block did not block")
import numpy as np
from tofly.report import build_report
wp = np.array(json.loads(sys.argv[1]))
build_report(wp, accel_max=10.5, gravity=(0, 0, -9.8), out=sys.argv[2])
print("rotorpy" in sys.modules)
"""


def test_without_rotorpy_the_section_is_one_line_and_the_report_is_whole(tmp_path):
    """A real absence: every import of rotorpy fails in a fresh interpreter (a meta-path finder that refuses
    it), and ``build_report`` (what ``tofly report`` calls) still writes every file."""
    out = tmp_path / "rep"
    done = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(BLOCKED), json.dumps(SMALL.tolist()), str(out)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["False"]
    assert {p.name for p in Path(out).iterdir()} == {"report.md", "summary.json", *FIGURES}
    s = json.loads((out / "summary.json").read_text(encoding="utf-8"))["flown_in_simulation"]
    assert s["flown"] is False and s["vehicle"] == "crazyflie"
    assert s["note"].startswith("Not flown: rotorpy, the optional extra tofly[sim], is not installed")
    md = (out / "report.md").read_text(encoding="utf-8")
    assert f"## Flown in simulation\n\n{s['note']}\n\n## Figures" in md
    assert "\n" not in s["note"]
