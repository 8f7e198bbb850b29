"""The implicit DEM (docs/physics.md §15.1) against the explicit one on the
mud drop, and the paper's constants at the MPS step.

The analytic tests (restitution, incline, bond break, momentum, the paper's
lump at rest) are the core's: crates/demps-core/tests/dem.rs.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from demps.case import CaseError, load_case
from demps.compare import impact_time, read_solid_metrics
from demps.runner import run
from demps import open_simulation

IMPACT = 0.143  # s: free fall of 10 cm


def _metrics_at(case, out_dir, t):
    """The solid_metrics.csv row nearest t of a run of `case` into out_dir."""
    run(open_simulation(case), out_dir=out_dir, progress=False, quiet=True)
    data = np.genfromtxt(out_dir / "solid_metrics.csv", delimiter=",", names=True)
    return data[np.argmin(np.abs(data["time"] - t))]


def _after_impact(case, out_dir, after):
    """The solid_metrics.csv row nearest `after` s past the impact, the
    impact found as `demps compare` finds it."""
    run(open_simulation(case), out_dir=out_dir, progress=False, quiet=True)
    rows = read_solid_metrics(out_dir)
    t = impact_time(rows) + after
    return min(rows, key=lambda r: abs(r["time"] - t))


def test_one_implicit_step_per_mps_step_reproduces_the_explicit_mud_drop(tmp_path):
    """The shipped mud drop, 100 explicit sub-steps against one implicit
    step per MPS step, at impact + 0.1 s as `demps compare` reads it (the
    targets: broken bonds within 10 %, width and thickness within 5 %).
    Measured at t = 0.248 s: 63 and 63 broken bonds, width 0.1970 and
    0.2007 m, thickness 0.02085 and 0.02162 m (the pieces: 3 and 5; with 4
    implicit steps per MPS step 3, docs/validation.md)."""
    explicit = load_case("cases/mud_drop.toml")
    implicit = dataclasses.replace(explicit, dem=dataclasses.replace(
        explicit.dem, integrator="implicit", substeps=1))
    a = _after_impact(explicit, tmp_path / "explicit", 0.1)
    b = _after_impact(implicit, tmp_path / "implicit", 0.1)
    assert a["broken_bonds"] > 20, "the explicit run must break bonds for the test to mean much"
    assert abs(b["broken_bonds"] - a["broken_bonds"]) <= 0.1 * a["broken_bonds"]
    for key in ("width", "thickness"):
        assert abs(b[key] - a[key]) <= 0.05 * a[key], (key, a[key], b[key])


def test_the_paper_constants_run_at_the_mps_step_and_keep_the_lump_whole(tmp_path):
    """cases/mud_drop_paper_constants.toml: k_n = 1e6, eta_n = 1e5 (explicit
    limit 8.8e-7 s) in one implicit step of 2.5e-4 s. The lump enters the
    water whole: a bond breaks only under k_n 0.1 d = 1000 N held for
    eta_n/k_n = 0.1 s (docs/validation.md)."""
    case = load_case("cases/mud_drop_paper_constants.toml").with_overrides(end=IMPACT + 0.05)
    row = _metrics_at(case, tmp_path / "run", IMPACT + 0.05)
    assert row["broken_bonds"] == 0
    assert row["clusters_bonded"] == 1
    # Still the paper's hexagon: 7 grains of 1.0746 l0 across, l0 = 1 cm.
    assert abs(row["width"] - 6 * 1.0746 * 0.01 - 0.01) < 0.05 * row["width"]


def test_the_explicit_integrator_refuses_the_paper_constants_at_that_step():
    """The same case with the explicit integrator is refused at set-up,
    naming the limit, the key and the sub-steps it needs."""
    case = load_case("cases/mud_drop_paper_constants.toml")
    explicit = dataclasses.replace(case, dem=dataclasses.replace(case.dem, integrator="explicit",
                                                                 substeps=100))
    with pytest.raises(CaseError, match=r"dashpot limit .* dem.substeps >= \d+"):
        open_simulation(explicit)


def test_an_unknown_integrator_is_refused_with_file_field_and_value(tmp_path):
    text = open("cases/mud_drop.toml").read().replace("[dem]\n", '[dem]\nintegrator = "backward"\n')
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(CaseError) as e:
        load_case(path)
    msg = str(e.value)
    assert "bad.toml" in msg and "dem.integrator" in msg and "backward" in msg


def _dry_lump_drop(tmp_path, name, **dem):
    """cases/dem_lump_drop.toml (dry DEM, the paper's lump onto a floor) with
    [dem] and time.dt replaced; returns its last diagnostics row and the
    number of broken bonds."""
    case = load_case("cases/dem_lump_drop.toml")
    dt = dem.pop("dt", case.time.dt)
    case = dataclasses.replace(case, time=dataclasses.replace(case.time, dt=dt),
                               dem=dataclasses.replace(case.dem, **dem))
    out = tmp_path / name
    run(open_simulation(case), out_dir=out, progress=False, quiet=True)
    diag = np.genfromtxt(out / "diagnostics.csv", delimiter=",", names=True)
    broken = len(np.atleast_1d(np.genfromtxt(out / "broken_bonds.csv", delimiter=",", names=True)))
    return diag[-1], broken


def test_the_dry_dem_with_one_implicit_step_reproduces_the_explicit_impact(tmp_path):
    """The dry lump drop (a 1.8 m/s impact that compresses contacts by a
    third of d and breaks 10 bonds): 100 explicit sub-steps of 5e-7 s
    against one implicit step of 1e-4 s (200 times longer). Measured: 10
    and 10 bonds; kinetic energy at 0.3 s 0.3690 and 0.3683 J/m. At 2.5e-4
    s the implicit run breaks 13 (docs/validation.md)."""
    a, broken_a = _dry_lump_drop(tmp_path, "explicit")
    b, broken_b = _dry_lump_drop(tmp_path, "implicit", dt=1e-4, integrator="implicit", substeps=1)
    assert broken_a == 10 and broken_b == broken_a
    assert abs(b["kinetic_energy"] - a["kinetic_energy"]) < 0.01 * a["kinetic_energy"]
    assert abs(b["max_speed"] - a["max_speed"]) < 0.01 * a["max_speed"]
