"""The time loop: exact output times, rejected steps, collapse and failures."""

import numpy as np
import pytest

from avaflow1d.driver import integrate
from avaflow1d.errors import StepRejected
from avaflow1d.solvers.base import Observation


class Toy:
    """dy/dt = 1 with a stable step that the test controls."""

    def __init__(self, step_of_t, reject_above=np.inf):
        self.step_of_t, self.reject_above, self.calls = step_of_t, reject_above, []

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
