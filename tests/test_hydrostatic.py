"""Hydrostatic tank, 2D and 3D (shipped cases): pressure against
p = rho g (H - z), no particle through a wall, PPE converged.

Tolerances: standard MPS pressure is noisy particle by particle, so the
test compares the time-averaged pressure binned by depth (one l0 per bin)
after the start-up transient. 2D: the shipped case for its full 5 s; the
binned profile is within 3 % (measured 0.5-1 %), the bottom bin within 5 %.
3D: a short run (the fast suite; `pytest -m slow` runs the full case),
within 10 % (measured 7 % at 0.3 s, still settling).
"""
import pytest

pytest.importorskip("demps._core")
from demps.case import load_case  # noqa: E402
from demps.validation import hydrostatic  # noqa: E402


def test_hydrostatic_2d_full_case():
    case = load_case("cases/hydrostatic_2d.toml")
    assert case.time.end >= 5.0
    r = hydrostatic.measure(case, settle=2.0)
    assert r.wall_passes == 0
    assert r.rel_l2_error < 0.03, r
    assert abs(r.bottom_pressure_ratio - 1) < 0.05, r
    assert r.max_ppe_iterations < case.scheme["ppe_max_iterations"]


def test_hydrostatic_3d_short():
    case = load_case("cases/hydrostatic_3d.toml").with_overrides(end=0.3)
    r = hydrostatic.measure(case, settle=0.15)
    assert r.wall_passes == 0
    assert r.rel_l2_error < 0.10, r
    assert abs(r.bottom_pressure_ratio - 1) < 0.10, r


@pytest.mark.slow
def test_hydrostatic_3d_full_case():
    case = load_case("cases/hydrostatic_3d.toml")
    r = hydrostatic.measure(case)
    assert r.wall_passes == 0
    assert r.rel_l2_error < 0.05, r
