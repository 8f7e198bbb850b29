"""validation.solids.lump_pressure counts the steps after impact in which
the whole solid phase reads p = 0: checked on the shipped mud drop with
two-fluid, whose lump is a fluid of its own density under the water's
pressure and must not read p = 0 everywhere once it is under water (the
measured count is 0 of 400; docs/validation.md, solids), and against the
step count the window implies (impact + 0.1 s at the case's step)."""

from demps.case import load_case
from demps.validation import solids, suite


def test_a_two_fluid_lump_under_water_keeps_its_pressure():
    case = load_case(suite.shipped("mud_drop")).with_overrides(framework="two-fluid")
    r = solids.lump_pressure(case)
    # free fall from the case's drop height to the still level: 0.1466 s
    assert 0.14 < r.impact < 0.16
    assert abs(r.steps - round(solids.LUMP_WINDOW / case.time.dt)) <= 1
    assert r.zero_steps <= 0.05 * r.steps, r
