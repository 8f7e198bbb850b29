"""Dry DEM runs from case files: validation of the DEM keys, the geometry of
lumps and hexagonal blocks, and what a run writes (contact network as VTK
lines, broken_bonds.csv). The DEM physics itself is tested against analytic
results in crates/demps-core/tests/dem.rs."""

import copy
import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from demps.case import Case, CaseError, load_case
from demps.geometry import hexagon_positions, hexagonal_block_positions

SRC = "cases/x.toml"

DEM = {
    "case": {"name": "grains", "dim": 2, "framework": "dem"},
    "particles": {"l0": 0.01},
    "time": {"end": 0.02, "dt": 5e-5},
    "materials": {"mud": {"density": 2650.0}},
    "geometry": {
        "tank": {"min": [0.0, 0.0], "max": [0.2, 0.2], "dummy_layers": 0},
        "lump": [{"material": "mud", "center": [0.1, 0.1]}],
    },
}


def error_of(d) -> str:
    with pytest.raises(CaseError) as e:
        Case.from_dict(d, source=SRC)
    return str(e.value)


def test_lump_is_the_paper_hexagon():
    p = hexagon_positions([0.0, 0.0], 4, 0.01)
    assert len(p) == 37
    d = np.linalg.norm(p[:, None] - p[None], axis=2)
    assert np.isclose(d[d > 1e-12].min(), 0.01)
    # 90 touching pairs (the paper's bonds)
    assert np.count_nonzero(np.isclose(d, 0.01)) // 2 == 90


def test_hexagonal_block_stays_inside_and_touches_at_l0():
    p = hexagonal_block_positions([0.0, 0.0], [0.1, 0.05], 0.01)
    assert p[:, 0].min() >= 0.005 - 1e-12 and p[:, 0].max() <= 0.095 + 1e-12
    assert p[:, 1].max() <= 0.045 + 1e-12
    d = np.linalg.norm(p[:, None] - p[None], axis=2)
    assert np.isclose(d[d > 1e-12].min(), 0.01)


def test_dem_case_resolves_paper_mud_defaults():
    c = Case.from_dict(DEM, source=SRC)
    assert c.framework == "dem" and c.dem.substeps == 100
    mud = c.materials["mud"].contact
    assert (mud["normal_stiffness"], mud["shear_stiffness"], mud["normal_damping"],
            mud["shear_damping"], mud["break_strain"], mud["cohesion"]) == (1e6, 1e5, 1e5, 1e4,
                                                                             0.1, True)
    assert Case.from_dict(c.resolved(), source=SRC) == c


@pytest.mark.parametrize("change, key", [
    (lambda d: d["dem"].update(substeps=0), "dem.substeps = 0"),
    (lambda d: d["dem"].update(skinn=0.1), "dem.skinn = 0.1: unknown key"),
    (lambda d: d["dem"].update(wall_material="rock"), 'dem.wall_material = "rock"'),
    (lambda d: d["materials"]["mud"].update(normal_stiffness=-1.0),
     "materials.mud.normal_stiffness = -1.0"),
    (lambda d: d["geometry"]["lump"][0].update(center=[0.02, 0.1]),
     "geometry.lump[0].center = [0.02, 0.1]"),
    (lambda d: d["geometry"]["lump"][0].update(side=1), "geometry.lump[0].side = 1"),
])
def test_bad_dem_input_names_key_and_value(change, key):
    d = copy.deepcopy(DEM)
    d["dem"] = {}
    change(d)
    msg = error_of(d)
    assert msg.startswith(f"{SRC}: {key}"), msg


def test_fluid_case_rejects_dem_pieces_and_needs_viscosity():
    d = copy.deepcopy(DEM)
    d["case"]["framework"] = "fluid"
    assert 'geometry.lump' in error_of(d)
    d["geometry"]["block"] = [{"material": "mud", "min": [0.0, 0.0], "max": [0.05, 0.05]}]
    del d["geometry"]["lump"]
    assert error_of(d).startswith(f"{SRC}: materials.mud.viscosity is missing")
    d["materials"]["mud"]["viscosity"] = 1e-6
    d["dem"] = {"substeps": 10}
    assert error_of(d).startswith(f"{SRC}: dem = ")


core = pytest.importorskip("demps._core")


def test_free_fall_of_a_bonded_lump_keeps_its_shape():
    import demps

    c = Case.from_dict(DEM, source=SRC)
    sim = demps.DemSimulation.from_case(c)
    assert sim.initial_bonds == 90 and sim.warnings() == []
    x0 = sim.positions()
    sim.advance(0.02)
    x1 = sim.positions()
    # Rigid translation by g t^2 / 2 (symplectic Euler: to O(dt t)).
    shift = x1 - x0
    assert np.allclose(shift, shift.mean(axis=0), atol=1e-12)
    assert abs(shift[0, 1] + 0.5 * 9.81 * 0.02 ** 2) < 9.81 * 0.02 * 5e-5
    assert sim.diagnostics()["bonds"] == 90


def test_a_sub_step_over_the_dashpot_limit_is_refused_with_the_fix():
    import demps

    d = copy.deepcopy(DEM)
    # delta t = 5e-5/20 = 2.5e-6 s > 2 m/(Z eta_n) = 2 x 0.265/(6 x 1e5) = 8.83e-7 s
    d["dem"] = {"substeps": 20}
    with pytest.raises(CaseError) as e:
        demps.DemSimulation.from_case(Case.from_dict(d, source=SRC))
    msg = str(e.value)
    assert msg.startswith(f"{SRC}: time.dt = 5e-05: with dem.substeps = 20"), msg
    assert "dashpot limit 2 m/(Z eta_n) = 8.83e-07 s" in msg and "Z = 6" in msg
    assert "materials.mud" in msg
    # 8.83e-7 x 20 = 1.767e-5 rounded down; 20 x 2.5e-6/8.83e-7 = 56.6 -> 57
    assert "use time.dt <= 1.76e-05 s or dem.substeps >= 57" in msg
    # Either fix passes the check.
    d["dem"] = {"substeps": 57}
    demps.DemSimulation.from_case(Case.from_dict(d, source=SRC))
    d["dem"] = {"substeps": 20}
    d["time"] = {"end": 0.02, "dt": 1.76e-5}
    demps.DemSimulation.from_case(Case.from_dict(d, source=SRC))


def test_the_paper_constants_at_the_soft_mud_step_are_refused_before_anything_runs(tmp_path):
    # cases/mud_drop.toml with its four softer constants deleted (the
    # paper's: k_n = 1e6 N/m, eta_n = 1e5 N s/m) keeps dt = 2.5e-4 s with 100
    # sub-steps: 2.5e-6 s against the dashpot limit 8.83e-7 s. This used to be
    # a warning that --quiet hid, then a Courant failure at step 1.
    text = Path("cases/mud_drop.toml").read_text()
    for k in ("normal_stiffness", "shear_stiffness", "normal_damping", "shear_damping"):
        text = "\n".join(line for line in text.splitlines() if not line.startswith(k))
    case = tmp_path / "paper_mud.toml"
    case.write_text(text)
    out = tmp_path / "run"
    r = subprocess.run([sys.executable, "-m", "demps", "run", str(case), "--out", str(out),
                        "--quiet"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2, r.stderr
    (line,) = r.stderr.strip().splitlines()
    assert line.startswith(f"demps: error: {case}: time.dt = 0.00025: with dem.substeps = 100")
    assert "use time.dt <= 8.83e-05 s or dem.substeps >= 284" in line
    assert not out.exists()


def test_adaptive_steps_stay_below_the_explicit_dem_limit():
    # The paper's mud (k_n = 1e6 N/m, eta_n = 1e5 N s/m) in the mud drop,
    # adaptive from a first step of 5e-5 s: the Courant number alone would
    # let the steps grow to the output interval, but 100 sub-steps are
    # stable only up to 100 x 2 m/(Z eta_n) = 8.83e-5 s (Z = 6). The steps
    # reach that limit and stay under it, and the lump stays whole.
    pytest.importorskip("demps._core")
    import demps

    d = load_case("cases/mud_drop.toml").resolved()
    for k in ("normal_stiffness", "shear_stiffness", "normal_damping", "shear_damping"):
        del d["materials"]["mud"][k]
    d["time"].update(dt=5e-5, adaptive=True, end=0.03)
    del d["time"]["dt_max"], d["time"]["dt_min"]
    case = Case.from_dict(d, source=SRC)
    assert case.time.dt_max == case.output.interval
    sim = demps.open_simulation(case)
    limit = 100 * 2 * case.materials["mud"].density * case.l0 ** 2 / (6 * 1e5)
    assert limit == pytest.approx(8.83e-5, rel=1e-3)
    steps = []
    while sim.time < 0.01:
        sim.advance(0.01, max_steps=1)
        steps.append(sim.dt)
    assert max(steps) <= limit * (1 + 1e-12)
    assert max(steps) >= limit * (1 - 1e-12)  # the limit binds
    assert len(sim.take_broken()["time"]) == 0


def test_lump_drop_run_writes_contacts_and_broken_bonds(tmp_path):
    out = tmp_path / "run"
    r = subprocess.run([sys.executable, "-m", "demps", "run", "cases/dem_lump_drop.toml",
                        "--end", "0.21", "--out", str(out), "--quiet"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert json.loads((out / "run.json").read_text())["status"] == "completed"
    rows = list(csv.DictReader((out / "broken_bonds.csv").open()))
    # The impact at 1.8 m/s (t = 0.19 s) breaks bonds; none break in the fall.
    assert len(rows) >= 5
    assert all(0.185 < float(b["time"]) < 0.21 and float(b["tension"]) > 0 for b in rows)
    from demps.output import read_pvd, read_vtu

    frames = read_pvd(out / "contacts.pvd")
    first, last = read_vtu(frames[0][1]), read_vtu(frames[-1][1])
    assert len(first.cell_data["normal_force"]) == 90 and first.cell_data["bonded"].all()
    assert first.points.shape == (180, 3)
    bonded = last.cell_data["bonded"].astype(bool) & ~last.cell_data["with_wall"].astype(bool)
    # Broken bonds are gone; cohesive grains that touch anew bond again.
    assert 90 - len(rows) <= bonded.sum() < 90
    diag = list(csv.DictReader((out / "diagnostics.csv").open()))
    assert int(diag[-1]["broken_total"]) == len(rows)


def test_contact_network_opens_in_vtk(tmp_path):
    vtk = pytest.importorskip("vtk")
    import demps

    sim = demps.DemSimulation.from_case(Case.from_dict(DEM, source=SRC))
    sim.run(out_dir=tmp_path / "r", quiet=True)
    r = vtk.vtkXMLUnstructuredGridReader()
    r.SetFileName(str(sorted((tmp_path / "r" / "frames").glob("contacts_*.vtu"))[-1]))
    r.Update()
    g = r.GetOutput()
    assert g.GetNumberOfCells() == 90 and g.GetCellType(0) == 3  # VTK_LINE
    names = {g.GetCellData().GetArrayName(i) for i in range(g.GetCellData().GetNumberOfArrays())}
    assert {"normal_force", "tangential_force", "bonded"} <= names
