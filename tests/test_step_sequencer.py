"""The step sequence: contact weights that ramp without a jump, lift-off and touchdown as events, late steps counted."""

import numpy as np
import pytest

from harpy_wbc.locomotion.step_sequencer import StepSequencer, StepTiming

TIMING = StepTiming(swing_time=0.3, double_support_time=0.1, ramp_time=0.05, freeze_time=0.05, descent_speed=0.2,
                    touch_tolerance=0.005, step_height=0.05, approach_height=0.0)


def _walking(t0=1.0):
    seq = StepSequencer(TIMING, "left")
    assert seq.phase == "stand" and seq.stance == "right"  # the stand ends with a "touchdown" of the other foot
    seq.begin(t0, "left")
    return seq


@pytest.mark.parametrize("since", [0.0, 0.01, 0.025, 0.05, 0.07, 0.0999])
def test_double_support_ramps_the_landed_foot_in_and_the_other_out(since):
    seq = _walking()
    contact = {}
    lift = seq.double_support(1.0 + since, contact)
    assert contact["left"] == pytest.approx(min(1.0, since / 0.05))
    assert contact["right"] == pytest.approx(1.0 - since / 0.1)
    assert not lift


def test_a_swing_lifts_off_after_the_double_support_and_lands_on_contact():
    seq = _walking()
    assert seq.double_support(1.1, {})  # the double support is over
    start, landing = np.array([0.0, -0.1, 0.02]), np.array([0.2, -0.1, 0.02])
    seq.lift_off(1.1, start, landing)
    assert seq.phase == "swing" and seq.liftoffs == [(1.1, "right")]
    assert seq.time_to_touchdown(1.2) == pytest.approx(0.2)
    p, v, _ = seq.swing_reference(1.25)  # mid-swing: above the line between start and landing
    assert p[2] > 0.03 and abs(p[0] - 0.1) < 0.02
    assert not seq.landed(1.2, clearance=0.0)  # within its first half a swing foot is not down, whatever it touches
    assert seq.landed(1.3, clearance=0.001)
    seq.touch_down(1.3, np.array([0.19, -0.1, 0.02]), np.zeros(3), np.array([0.3, 0.0, 0.0]))
    assert (seq.phase, seq.stance, seq.touchdown_time, seq.steps, seq.late_touchdowns) == ("double", "right", 1.3, 1, 0)
    record = seq.touchdowns[0]
    assert np.allclose(record["planned"], [0.2, -0.1]) and np.allclose(record["actual"], [0.19, -0.1])
    assert seq.time_to_touchdown(1.35) == pytest.approx(0.35)  # the rest of this double support and a swing


def test_a_late_swing_keeps_reaching_down_and_is_counted():
    seq = _walking()
    seq.lift_off(1.1, np.array([0.0, -0.1, 0.02]), np.array([0.2, -0.1, 0.02]))
    p, v, a = seq.swing_reference(1.5)  # 0.1 s past the curve's end
    assert p[2] == pytest.approx(0.02 - 0.2 * 0.1) and v[2] == pytest.approx(-0.2) and not a.any()
    assert not seq.retargetable(1.36)  # frozen in its last 50 ms
    seq.touch_down(1.5, p, np.zeros(3), np.zeros(3))
    assert seq.late_touchdowns == 1
