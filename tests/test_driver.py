"""The time loop: exact output times, rejected steps, collapse and failures."""

import numpy as np
import pytest

from avaflow1d.driver import integrate
from avaflow1d.errors import StepRejected
from avaflow1d.solvers.base import Observation


class Toy:
    """dy/dt = 1 with a stable step that the test controls."""

    def __init__(self, step_of_t, reject_above=np.inf, resting=lambda t: False):
        self.step_of_t, self.reject_above, self.calls = step_of_t, reject_above, []
        self.resting = resting

    def initial_state(self):
        return 0.0

    def max_step(self, t):
        return self.step_of_t(t)

    def step(self, t, dt):
        if dt > self.reject_above:
            raise StepRejected(self.reject_above, "too long")
        self.calls.append(dt)
        return t + dt

    def steps_per_call(self):
        return 1

    def check(self, state, t):
        pass

    def observe(self, t):
        return Observation(np.array([t]), np.array([0.0]), np.nan, np.nan)

    def at_rest(self, t):
        return self.resting(t)


def test_lands_on_output_times_with_equal_steps():
    toy = Toy(lambda t: 0.3)
    rec = integrate(toy, [0.0, 1.0, 1.05], budget=False)
    assert rec.times == [0.0, 1.0, 1.05] and rec.status == "success"
    assert toy.calls[:4] == pytest.approx([0.25] * 4)  # 1.0 in 4 equal steps, none longer than 0.3
    assert [o.h[0] for o in rec.observations] == pytest.approx([0.0, 1.0, 1.05])


def test_rejected_steps_are_retried_shorter():
    toy = Toy(lambda t: 0.5, reject_above=0.2)
    rec = integrate(toy, [0.0, 1.0], budget=False)
    assert rec.status == "success" and rec.rejected >= 1
    assert max(toy.calls) <= 0.2 and sum(toy.calls) == pytest.approx(1.0)


def test_collapsing_step_stops_the_run():
    toy = Toy(lambda t: max(1e-13, 0.5 * (0.5 - t)))  # Zeno: never reaches t = 0.5
    rec = integrate(toy, [0.0, 0.25, 1.0], budget=False)
    assert rec.status == "failed" and "time step collapsed" in rec.message
    assert rec.times[:2] == [0.0, 0.25] and rec.last_good and 0.25 < rec.times[-1] < 0.5


# -- until rest ---------------------------------------------------------------------

def test_stops_once_at_rest_for_the_span_and_lands_on_its_end():
    toy = Toy(lambda t: 0.3, resting=lambda t: t >= 0.7)
    rec = integrate(toy, [0.0, 1.0, 2.0, 3.0], budget=False, rest_span=0.5)
    # Steps of 0.25 to t = 1: rest from t = 0.75 (the first state at rest), so the
    # run stops at 0.75 + 0.5 = 1.25 exactly and records the deposit there.
    assert rec.status == "success" and rec.stop_reason == "rest"
    assert rec.rest_time == pytest.approx(0.75) and rec.times == pytest.approx([0.0, 1.0, 1.25])
    assert rec.times[-1] == rec.rest_time + 0.5
    assert rec.observations[-1].h[0] == pytest.approx(1.25)
    assert "at rest (every velocity exactly 0) since t = 0.75" in rec.message
    assert sum(toy.calls) == pytest.approx(1.25)


def test_rest_that_ends_starts_the_span_again():
    toy = Toy(lambda t: 0.1, resting=lambda t: 0.3 <= t < 0.55 or t >= 1.0)
    rec = integrate(toy, [0.0, 2.0], budget=False, rest_span=0.4)
    assert rec.stop_reason == "rest" and rec.rest_time == pytest.approx(1.0)
    assert rec.times[-1] == pytest.approx(1.4)


def test_at_rest_from_the_start():
    toy = Toy(lambda t: 0.3, resting=lambda t: True)
    rec = integrate(toy, [0.0, 5.0], budget=False, rest_span=1.0)
    assert rec.rest_time == 0.0 and rec.times == [0.0, 1.0] and rec.stop_reason == "rest"


def test_no_rest_by_the_safety_end_time_says_so():
    toy = Toy(lambda t: 0.3, resting=lambda t: t >= 1.7)  # steps of 0.25: rest from 1.75
    rec = integrate(toy, [0.0, 1.0, 2.0], budget=False, rest_span=0.5)
    assert rec.status == "success" and rec.stop_reason == "t_max" and rec.times == [0.0, 1.0, 2.0]
    assert np.isnan(rec.rest_time)
    assert rec.message.startswith("not at rest by the safety end time t = 2 (every velocity 0 since t = 1.75, less than the rest span 0.5)")
    plain = integrate(Toy(lambda t: 0.3), [0.0, 1.0], budget=False)
    assert plain.stop_reason == "end" and plain.message == "" and plain.rest_span is None
