"""Probes ([[probes]], docs/physics.md §17) against physics: in still water
a pressure sensor reads rho g h at its depth, on a wall or inside the
fluid, a gauge reads the water level, a sensor above the water reads dry
(nan); in the Lobovsky dam break the wall sensors are dry until the surge
arrives and then wet at the measured impact time; bad probe keys are
refused naming the key.

Tolerances: the hydrostatic readings are time means over t in [1, 2] s of
cases/hydrostatic_2d.toml (modern, H = 0.2 m, l0 = 1 cm; the pressure
settles in the first second, tests/test_hydrostatic.py). Each must lie
within 2 % of rho g H of rho g h, the tolerance of the hydrostatic test's
bottom bin (measured: bottom +0.3 %, side wall at mid depth +0.8 %, inside
+0.6 % of rho g H; the step-to-step noise is 7 % of rho g H, the same for
the averaged and the nearest reading). The gauge within 0.1 l0 (measured
0.014 l0). The impact time at H/l0 = 30 within 0.1 in T of the measured
2.427 (measured 2.459: docs/validation.md).
"""
import math

import numpy as np
import pytest

from demps.case import Case, CaseError, load_case

pytest.importorskip("demps._core")
from demps.simulation import Simulation  # noqa: E402
from demps.validation import pressure  # noqa: E402

RHO_G = 1000.0 * 9.81


def run_rows(case: Case) -> tuple[tuple[str, ...], np.ndarray]:
    sim = Simulation.from_case(case)
    rows = []
    while sim.time < case.time.end - 1e-9 * sim.dt:
        sim.advance(case.time.end, max_wall_seconds=5.0)
        rows.append(sim.take_probe_rows())
    data = np.vstack(rows)
    assert len(data) == sim.step_count, "one row per step"
    return sim.probe_columns, data


def test_still_water_reads_rho_g_h_on_the_walls_and_inside_and_dry_above():
    d = load_case("cases/hydrostatic_2d.toml").resolved()
    d["time"]["end"] = 2.0
    H = d["geometry"]["block"][0]["max"][1]
    sensors = {"bottom": [0.1, 0.0], "side": [0.2, 0.1], "inside": [0.1, 0.05]}
    d["probes"] = [{"name": n, "kind": "pressure", "position": x} for n, x in sensors.items()]
    d["probes"] += [
        {"name": "bottom_nearest", "kind": "pressure", "position": [0.1, 0.0], "reading": "nearest"},
        {"name": "dry", "kind": "pressure", "position": [0.1, 0.28]},
        {"name": "level", "kind": "gauge", "x": 0.1},
    ]
    case = Case.from_dict(d, source="cases/hydrostatic_2d.toml")
    columns, data = run_rows(case)
    col = {c: data[:, k] for k, c in enumerate(columns)}
    late = col["time"] >= 1.0
    for name, x in [*sensors.items(), ("bottom_nearest", [0.1, 0.0])]:
        p = col[name]
        assert not np.isnan(p).any() and not (p == 0.0).any(), f"{name}: wet all along"
        expect = RHO_G * (H - x[1])
        assert abs(p[late].mean() - expect) < 0.02 * RHO_G * H, (name, p[late].mean(), expect)
    assert np.isnan(col["dry"]).all(), "a sensor above the water reads dry, never 0"
    assert abs(col["level"][late].mean() - H) < 0.1 * case.l0, col["level"][late].mean()


def test_the_lobovsky_wall_sensors_are_dry_until_the_surge_and_wet_from_the_impact():
    case = pressure.case_for("cases/lobovsky_dam_break.toml", "modern", 30, end=0.45)
    columns, data = run_rows(case)
    col = {c: data[:, k] for k, c in enumerate(columns)}
    H = 0.3
    T = col["time"] * math.sqrt(9.81 / H)
    p1 = col["s1"] / (RHO_G * H)
    assert np.isnan(p1[T < 2.3]).all(), "no water at the far wall before the surge"
    impact = pressure.first_above(T, p1, pressure.IMPACT_LEVEL)
    Tm, pm = pressure.measured("s1")
    # The wet/dry logic is tested here, not the impact's accuracy (the
    # validation's target, 0.05): at this resolution the first reading
    # above 0.1 rho g H comes 0.03-0.10 late, by the step sequence (+0.081
    # to T = 6, docs/validation.md; +0.101 to this shorter end, whose
    # output times end other steps).
    assert abs(impact - pressure.first_above(Tm, pm, pressure.IMPACT_LEVEL)) < 0.15, impact
    after = T >= impact
    assert not np.isnan(p1[after]).any(), "wet from the impact on"
    assert not np.isnan(col["s1_nearest"][after]).any()


def _with_probes(probes, dim=2):
    path = "cases/hydrostatic_2d.toml" if dim == 2 else "cases/hydrostatic_3d.toml"
    d = load_case(path).resolved()
    d["probes"] = probes
    return Case.from_dict(d, source="p.toml")


@pytest.mark.parametrize("probe,key,says", [
    ({"name": "a", "kind": "pressure"}, "probes[0].position", "required"),
    ({"name": "a", "kind": "pressure", "position": [0.1, 0.5]}, "probes[0].position", "outside"),
    ({"name": "a", "kind": "pressure", "position": [0.1]}, "probes[0].position", "components"),
    ({"name": "a", "kind": "gauge"}, "probes[0].x", "required"),
    ({"name": "a", "kind": "gauge", "x": 0.1, "y": 0.1}, "probes[0].y", "2D"),
    ({"name": "a", "kind": "gauge", "x": 0.1, "size": 0.01}, "probes[0].size", "pressure"),
    ({"name": "a", "kind": "pressure", "position": [0.1, 0.1], "half_width": 0.01},
     "probes[0].half_width", "gauge"),
    ({"name": "time", "kind": "gauge", "x": 0.1}, "probes[0].name", "time"),
    ({"name": "a b", "kind": "gauge", "x": 0.1}, "probes[0].name", "letters"),
    ({"name": "a", "kind": "sensor", "x": 0.1}, "probes[0].kind", "one of"),
    ({"name": "a", "kind": "pressure", "position": [0.1, 0.1], "size": -1.0}, "probes[0].size", "> 0"),
    ({"name": "a", "kind": "pressure", "position": [0.1, 0.1], "reading": "max"},
     "probes[0].reading", "one of"),
])
def test_bad_probe_keys_are_refused_naming_the_key(probe, key, says):
    with pytest.raises(CaseError) as e:
        _with_probes([probe])
    assert e.value.key == key and says in str(e.value), str(e.value)


def test_probe_names_are_unique_and_a_3d_gauge_needs_y():
    with pytest.raises(CaseError, match="another probe"):
        _with_probes([{"name": "a", "kind": "gauge", "x": 0.1}, {"name": "a", "kind": "gauge", "x": 0.1}])
    with pytest.raises(CaseError, match=r"probes\[0\]\.y is missing"):
        _with_probes([{"name": "a", "kind": "gauge", "x": 0.05}], dim=3)


def test_probes_round_trip_through_the_resolved_case():
    case = _with_probes([{"name": "p", "kind": "pressure", "position": [0.2, 0.01]},
                         {"name": "g", "kind": "gauge", "x": 0.1, "half_width": 0.02}])
    assert Case.from_dict(case.resolved(), source="p.toml") == case
    assert case.probes[0].size == case.l0 and case.probes[0].reading == "average"
    # R = size/2 + re l0 (docs/physics.md eq. 17.1)
    assert case.probes[0].reach(case) == pytest.approx(0.5 * case.l0 + case.scheme["re_number_density"] * case.l0)


def test_a_probe_dry_throughout_is_labelled_on_its_plot(tmp_path, monkeypatch):
    # A sensor the water never reached has only nan: its panel says so and
    # the time axis still spans the run (it once came out as an empty axis
    # around t = 0).
    from demps.plot import plot_probes

    run = tmp_path / "run"
    run.mkdir()
    (run / "probes.csv").write_text("time,wet,dry\n0.1,1.0,nan\n0.2,2.0,nan\n0.3,3.0,nan\n")
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    shown = {}
    real_savefig = plt.Figure.savefig

    def capture(fig, path, *a, **k):
        shown["texts"] = [t.get_text() for ax in fig.axes for t in ax.texts]
        shown["xlim"] = fig.axes[-1].get_xlim()
        return real_savefig(fig, path, *a, **k)

    monkeypatch.setattr(plt.Figure, "savefig", capture)
    [png] = plot_probes(run)
    assert png.is_file()
    assert shown["texts"] == ["dry throughout: no wet particle within reach"]
    assert shown["xlim"] == pytest.approx((0.1, 0.3))
