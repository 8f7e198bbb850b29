"""Every shipped case parses and runs its first steps through the CLI,
writing a readable run directory (the smoke run of each case in CI)."""
import json
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("demps._core")

CASES = sorted(Path("cases").glob("*.toml"))


@pytest.mark.parametrize("case", CASES, ids=[c.stem for c in CASES])
def test_case_runs_first_steps(case, tmp_path):
    out = tmp_path / case.stem
    r = subprocess.run([sys.executable, "-m", "demps", "run", str(case), "--end", "0.01",
                        "--out", str(out), "--quiet"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    run = json.loads((out / "run.json").read_text())
    assert run["status"] == "completed"
    assert run["steps"] >= 1
    rows = (out / "diagnostics.csv").read_text().splitlines()
    assert len(rows) >= 3  # header, t = 0, t = end
    assert (out / "particles.pvd").is_file()


def test_validate_writes_figures_and_table(tmp_path):
    doc = tmp_path / "validation.md"
    doc.write_text("# V\n\n<!-- BEGIN hydrostatic -->\nold\n<!-- END hydrostatic -->\n\nkept\n")
    r = subprocess.run([sys.executable, "-m", "demps", "validate", "hydrostatic", "--schemes", "modern",
                        "--end", "0.04", "--out", str(tmp_path / "fig"), "--doc", str(doc)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    text = doc.read_text()
    assert "old" not in text and "kept" in text
    assert "| hydrostatic_2d | modern |" in text and "| hydrostatic_3d | modern |" in text
    assert (tmp_path / "fig" / "hydrostatic_2d_modern.png").stat().st_size > 10_000
