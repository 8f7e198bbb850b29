"""Progress of long commands (demps.progress): on stderr, throttled when not
a terminal, silenced by --quiet, with the whole command's share and ETA
across the runs of `demps compare` and `demps validate`.

`demps compare`'s progress is checked on a real comparison in
test_cli.py (test_compare_draws_fig2_and_plot_contacts_draws_fig3), and
`demps validate`'s in test_packaging.py (test_validate_from_an_empty_folder).
"""

import io
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
try:
    import demps
except ImportError:  # not installed: use the source tree
    sys.path.insert(0, str(ROOT / "python"))
    import demps

from demps import cli, progress  # noqa: E402
from demps.progress import LineReporter, Overall, make_counter, make_reporter, stage  # noqa: E402


class Clock:
    """A wall clock the test moves by hand."""

    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t


def chunk(steps=10, wall=0.5):
    return {"steps": steps, "wall_seconds": wall,
            "last": {"dt": 1e-3, "ppe_iterations": 12, "courant": 0.1}}


# --- throttling when not a terminal ------------------------------------------------

def test_lines_at_the_start_every_tenth_and_every_30_s():
    clock = Clock()
    th = progress._Throttle(clock=clock)
    assert th.due(0.01)                       # the first report
    assert not th.due(0.05)                   # neither 10 % nor 30 s later
    clock.t += 29.0
    assert not th.due(0.08)
    assert th.due(0.1)                        # 10 % crossed
    clock.t += 30.0
    assert th.due(0.12)                       # 30 s since the last line
    assert not th.due(0.15)
    assert th.due(1.0)                        # the end crosses the last tenth


def test_a_count_says_nothing_in_its_first_second():
    clock = Clock()
    th = progress._Throttle(after=1.0, clock=clock)
    assert not th.due(0.5) and not th.due(1.0)
    clock.t += 1.0
    assert th.due(1.0)


def test_a_long_run_logs_about_a_dozen_lines():
    err = io.StringIO()  # not a terminal
    rep = make_reporter(0.0, 1.0, stream=err)
    assert isinstance(rep, LineReporter)
    for k in range(1, 1001):
        rep.update(k / 1000, chunk(), 10 * k)
    rep.close()
    lines = err.getvalue().splitlines()
    assert 11 <= len(lines) <= 12, lines
    assert lines[0].startswith("demps: t = 0.001/1 s (  0%), 10 steps, 20 steps/s")
    assert "(100%)" in lines[-1] and "ETA 0.0 s" in lines[-1]


def test_a_slow_run_does_not_read_zero_steps_per_second():
    err = io.StringIO()
    LineReporter(0.0, 1.0, stream=err).update(0.5, chunk(steps=1, wall=3.0), 1)
    assert "1 steps, 0.33 steps/s," in err.getvalue()


def test_quiet_says_nothing(capsys):
    rep = make_reporter(0.0, 1.0, quiet=True)
    rep.update(1.0, chunk(), 1)
    counter = make_counter(3, "drawing frames", quiet=True)
    for _ in range(3):
        counter.advance()
    counter.close()
    whole = Overall("validate", [1, 1], quiet=True)
    with whole.part(0, "one"):
        pass
    whole.close()
    with stage("setting up", announce=True, quiet=True):
        pass
    assert capsys.readouterr().err == ""


# --- commands of several runs ---------------------------------------------------------

def test_overall_weights_the_parts_and_runs_repeat_its_share():
    clock = Clock()
    err = io.StringIO()
    whole = Overall("validate", [1.0, 3.0], stream=err, clock=clock)
    with whole.part(0, "small"):
        clock.t += 10.0
        rep = LineReporter(0.0, 1.0, stream=err)
        rep.update(1.0, chunk(), 100)           # the small run, done: 1/4 of the whole
    with whole.part(1, "big"):
        assert whole.fraction(1, 0.5) == pytest.approx(0.625)
        clock.t += 20.0
        rep = LineReporter(0.0, 1.0, stream=err)
        rep.update(0.5, chunk(), 100)
    rep = LineReporter(0.0, 1.0, stream=err)    # outside any part: no whole's share
    rep.update(1.0, chunk(), 100)
    clock.t += 10.0
    whole.close()
    lines = err.getvalue().splitlines()
    assert lines[0] == "demps: validate [1/2] small (validate 0% done, elapsed 0.0 s, ETA ?)"
    assert lines[1].endswith("; validate 25% done, elapsed 10.0 s, ETA 30.0 s")
    assert lines[2] == "demps: validate [2/2] big (validate 25% done, elapsed 10.0 s, ETA 30.0 s)"
    # 30 s for 62.5 %: 18 s left
    assert lines[3].endswith("; validate 62% done, elapsed 30.0 s, ETA 18.0 s")
    assert "validate" not in lines[4]
    assert lines[5] == "demps: validate: 2 runs in 40.0 s"


def test_a_slow_set_up_says_how_long_it_took(monkeypatch):
    err = io.StringIO()
    with progress.setup_stage("tiny", 100, stream=err):
        pass
    assert err.getvalue() == ""                 # small and quick: nothing
    with progress.setup_stage("big", 50_000, stream=err):
        pass
    assert err.getvalue() == "demps: setting up big (up to 50,000 particles) ...\n"
    monkeypatch.setattr(progress, "SLOW_SECONDS", -1.0)
    err = io.StringIO()
    with progress.setup_stage("tiny", 100, stream=err):
        pass
    assert err.getvalue().startswith("demps: setting up tiny (up to 100 particles): took ")


# --- demps plot on a tiny run ------------------------------------------------------------

from tiny_case import TINY_TOML as TINY  # noqa: E402


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    pytest.importorskip("demps._core")
    d = tmp_path_factory.mktemp("tiny")
    (d / "tiny.toml").write_text(TINY)
    assert cli.main(["run", str(d / "tiny.toml"), "--out", str(d / "run"), "--quiet"]) == 0
    return d / "run"


def test_plot_counts_the_frames_read_and_drawn(tiny_run, capsys, monkeypatch):
    monkeypatch.setattr(progress, "QUIET_SECONDS", 0.0)  # a tiny plot is quicker than that
    assert cli.main(["plot", str(tiny_run), "--out", str(tiny_run / "p")]) == 0
    err = capsys.readouterr().err.splitlines()
    read = [ln for ln in err if ln.startswith("demps: reading frames: frame ")]
    drawn = [ln for ln in err if ln.startswith("demps: drawing frames: frame ")]
    assert read[-1].startswith("demps: reading frames: frame 5/5 (100%), elapsed ")
    assert [ln.split()[4] for ln in drawn] == ["1/5", "2/5", "3/5", "4/5", "5/5"]
    assert all(", ETA " in ln for ln in drawn) and drawn[-1].endswith("ETA 0.0 s")
    assert len(list((tiny_run / "p").glob("*.png"))) == 5
    assert cli.main(["plot", str(tiny_run), "--out", str(tiny_run / "q"), "--quiet"]) == 0
    assert capsys.readouterr().err == ""


def test_movie_counts_the_frames_encoded(tiny_run, capsys, monkeypatch):
    monkeypatch.setattr(progress, "QUIET_SECONDS", 0.0)
    assert cli.main(["plot", str(tiny_run), "--movie", "--frames", "0,2,4",
                     "--out", str(tiny_run / "m")]) == 0
    err = capsys.readouterr().err.splitlines()
    encoded = [ln.split()[4] for ln in err if ln.startswith("demps: encoding frames: frame ")]
    assert encoded == ["1/3", "2/3", "3/3"]
    assert (tiny_run / "m" / "pressure.mp4").stat().st_size > 0
