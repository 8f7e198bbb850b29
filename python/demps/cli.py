"""The `demps` command line.

    demps run [CASE] [--out DIR] [--end T] [--threads N] [--quiet] [--force]
    demps resume RUN [--from CHECKPOINT] [--end T] [--threads N] [--quiet]
    demps compare [CASE] [--models dem-mps,two-fluid,rigid] [--out DIR] [--end T]
    demps plot RUN [--color pressure|speed|kind] [--frames all|last|N,M] [--out DIR]
    demps plot RUN --contacts [--times T1,T2,...]
    demps plot RUN --probes
    demps plot RUN --movie [--color ...] [--frames ...] [--fps N]
    demps validate [hydrostatic|dam_break|rest|pressure|pressure_noise|solids|all] [--schemes paper,modern] [--resolutions N,M] [--coarse]
    demps info RUN
    demps show-defaults [--scheme paper|modern] [--dim 2|3]
    demps --version

CASE defaults to cases/mud_drop.toml (the paper's experiment), relative to
the working directory.

Errors are one line on stderr, ``demps: error: ...``, never a traceback
(``--debug`` shows it): exit code 2 for bad input (case file, missing or
unwritable file, bad option, bad plot selection), 1 for a simulation failure,
a missing compiled core or an internal error, 130 when interrupted.
"""

from __future__ import annotations

import argparse
import sys
import traceback
from pathlib import Path

from . import frameworks
from ._version import __version__
from .case import CaseError, load_case
from .checkpoint import CheckpointError
from .compare import AFTER_IMPACT, compare, format_table, impact_time, read_solid_metrics
from .figures import contacts_figure
from .info import summary
from .native import CoreNotBuiltError, core_version, is_simulation_error
from .orchestrate import resume_run, run_case
from .params import SCHEMES, lookup
from .plot import find_frames, movie_run, plot_probes, plot_run
from .reference import defaults_toml
from .rundir import RunDirError
from .validation import dam_break, hydrostatic, pressure, pressure_noise, solids

__all__ = ["main", "build_parser", "DEFAULT_CASE"]

DEFAULT_CASE = "cases/mud_drop.toml"

EXIT_OK, EXIT_FAILURE, EXIT_INPUT, EXIT_INTERRUPTED = 0, 1, 2, 130


def _positive_float(s: str) -> float:
    try:
        x = float(s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{s!r} is not a number") from None
    if not x > 0 or x == float("inf"):
        raise argparse.ArgumentTypeError(f"{s} must be a positive number")
    return x


def _positive_int(s: str) -> int:
    try:
        n = int(s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{s!r} is not an integer") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"{s} must be >= 1")
    return n


def _version_text() -> str:
    core = core_version()
    return f"demps {__version__} (core {core if core else 'not built'})"


def build_parser() -> argparse.ArgumentParser:
    debug = argparse.ArgumentParser(add_help=False)
    debug.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                       help="show the full traceback on errors")
    # Options that every command running the core shares.
    threads = argparse.ArgumentParser(add_help=False)
    threads.add_argument("--threads", type=_positive_int, metavar="N",
                         help="worker threads of the core (default: all cores)")

    parser = argparse.ArgumentParser(
        prog="demps", parents=[debug],
        description="DEM-MPS particle solver for solid-liquid two-phase flow.")
    parser.add_argument("--version", action="version", version=_version_text())
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True

    r = sub.add_parser("run", parents=[debug, threads], help="run a case",
                       description="Run a case file and write frames, diagnostics.csv "
                                   "and run.json to the output directory.")
    r.add_argument("case", nargs="?", default=DEFAULT_CASE, metavar="CASE",
                   help=f"case file (default: {DEFAULT_CASE})")
    r.add_argument("--out", metavar="DIR",
                   help="output directory (default: the case's output.directory, "
                        "runs/<case name>)")
    r.add_argument("--end", type=_positive_float, metavar="T",
                   help="simulated end time in s (overrides time.end)")
    r.add_argument("--quiet", action="store_true", help="no progress and no summary")
    r.add_argument("--force", action="store_true",
                   help="replace a run already in the output directory (deletes the files "
                        "demps wrote there, no others); without it such a run is refused")
    r.set_defaults(func=_cmd_run)

    s = sub.add_parser("resume", parents=[debug, threads], help="continue a run from a checkpoint",
                       description="Continue a run from its newest checkpoint (RUN/checkpoints/"
                                   "step_*.h5): the frames, diagnostics.csv and run.json "
                                   "continue where the checkpoint was taken, and the result "
                                   "is the uninterrupted run's, bit for bit.")
    s.add_argument("run", metavar="RUN", help="run directory")
    s.add_argument("--from", dest="checkpoint", metavar="CHECKPOINT",
                   help="checkpoint file to continue from (default: the newest in "
                        "RUN/checkpoints; a failure checkpoint only when named here)")
    s.add_argument("--end", type=_positive_float, metavar="T",
                   help="simulated end time in s (default: the end the run was asked for)")
    s.add_argument("--quiet", action="store_true", help="no progress and no summary")
    s.set_defaults(func=_cmd_resume)

    c = sub.add_parser("compare", parents=[debug, threads], help="one case in several solid frameworks "
                       "(the paper's Fig. 2)",
                       description="Run a case in each solid framework, draw them side by side "
                                   "at impact + 0.02 ... 0.10 s (Gotoh et al. 2003, Fig. 2) and "
                                   "print their solid metrics.")
    c.add_argument("case", nargs="?", default=DEFAULT_CASE, metavar="CASE",
                   help=f"case file (default: {DEFAULT_CASE})")
    c.add_argument("--models", default=",".join(frameworks.COMPARED), metavar="A,B,...",
                   help="frameworks to run, one row each (default: %(default)s)")
    c.add_argument("--out", metavar="DIR",
                   help="runs go to DIR/<framework>, the figure to DIR/fig2_compare.png "
                        "(default: runs/<case name>_compare)")
    c.add_argument("--end", type=_positive_float, metavar="T",
                   help="simulated end time in s (overrides time.end)")
    c.add_argument("--quiet", action="store_true", help="no progress bars")
    c.set_defaults(func=_cmd_compare)

    p = sub.add_parser("plot", parents=[debug], help="PNG snapshots of a run",
                       description="Write PNG snapshots of a run's frames.")
    p.add_argument("run", metavar="RUN", help="run directory (or its .pvd / a .vtu file)")
    p.add_argument("--color", choices=("pressure", "speed", "kind"), default=None,
                   help="what colours the moving particles (default: pressure, or speed for a DEM run)")
    p.add_argument("--frames", default="all", metavar="all|last|N,M",
                   help="frames to plot: all, last, or numbers like 0,10,-1 (default: all)")
    p.add_argument("--out", metavar="DIR", help="where the PNGs go (default: RUN/plots)")
    p.add_argument("--contacts", action="store_true",
                   help="draw the contact network instead (the paper's Fig. 3; dem and dem-mps "
                        "runs): one PNG, RUN/plots/contacts.png")
    p.add_argument("--probes", action="store_true",
                   help="plot the per-step records instead: every probe of probes.csv and "
                        "every column of bodies.csv against time, RUN/plots/probes.png and "
                        "bodies.png")
    p.add_argument("--movie", action="store_true",
                   help="one MP4 of the selected frames instead of PNGs, RUN/plots/<color>.mp4")
    p.add_argument("--fps", type=_positive_float, default=10.0, metavar="N",
                   help="with --movie: frames per second of the video (default: 10)")
    p.add_argument("--times", metavar="T1,T2,...",
                   help="with --contacts: simulated times in s (default: impact + 0.02 ... "
                        "0.10 s when the run has solid_metrics.csv, else 6 frames spread "
                        "over the run)")
    p.set_defaults(func=_cmd_plot)

    v = sub.add_parser("validate", parents=[debug, threads], help="run validation cases and write docs/validation.md",
                       description="Run shipped validation cases for the paper and modern schemes, "
                                   "compare with analytic solutions or measurements, write figures "
                                   "to docs/figures and the tables into docs/validation.md.")
    v.add_argument("name", nargs="?",
                   choices=("hydrostatic", "dam_break", "rest", "pressure", "pressure_noise", "solids", "all"),
                   default="all", help="rest: the 2D tank at rest for 20 s (about 2 min); "
                                       "pressure: the wall sensors of Lobovsky et al. 2014; pressure_noise: "
                                       "the 2D still tank at two fixed time steps, every step sampled, "
                                       "one scheme variant at a time (about 10 min); solids: "
                                       "Wu et al.'s (2014) falling and floating blocks (rigid)")
    v.add_argument("--schemes", default="paper,modern", metavar="A,B", help="schemes to run (default: paper,modern)")
    v.add_argument("--resolutions", default=None, metavar="N,M",
                   help="dam break: a/l0 values (default: 25,50,100); with `validate "
                        "pressure`: H/l0 values, multiples of 30 (default: 30,60)")
    v.add_argument("--coarse", action="store_true",
                   help="solids: the coarser of the two resolutions only (a few minutes)")
    v.add_argument("--end", type=_positive_float, metavar="T",
                   help="simulated end time in s (hydrostatic; pressure_noise: default 1, measured over its second half)")
    v.add_argument("--out", default="docs/figures", metavar="DIR", help="figures (default: docs/figures)")
    v.add_argument("--doc", default="docs/validation.md", metavar="FILE",
                   help="markdown file whose tables are rewritten (default: docs/validation.md)")
    v.set_defaults(func=_cmd_validate)

    i = sub.add_parser("info", parents=[debug], help="summary of a run directory",
                       description="Summarise a run directory: case, version, status and "
                                   "progress (run.json), the last row of diagnostics.csv, "
                                   "what failed (failure.json) and the checkpoints.")
    i.add_argument("run", metavar="RUN", help="run directory (holds run.json)")
    i.set_defaults(func=_cmd_info)

    d = sub.add_parser("show-defaults", parents=[debug], help="print a commented case with "
                       "every key and its default",
                       description="Print a complete case file: every section and key with "
                                   "its meaning, unit, range and equation as comments, set to "
                                   "its default, and example values for the required keys, so "
                                   "the output runs as it is (demps show-defaults > my.toml). "
                                   "Reference: docs/case-reference.md.")
    d.add_argument("--scheme", choices=tuple(SCHEMES), default=lookup("scheme", "name").default,
                   help="scheme preset whose defaults are shown (default: %(default)s)")
    d.add_argument("--dim", type=int, choices=(2, 3), default=2,
                   help="number of space dimensions (default: 2)")
    d.set_defaults(func=_cmd_show_defaults)
    return parser


def _cmd_run(args) -> int:
    case = load_case(args.case).with_overrides(end=args.end, directory=args.out)
    run_case(case, threads=args.threads, progress=not args.quiet, quiet=args.quiet,
             force=args.force)
    return EXIT_OK


def _cmd_resume(args) -> int:
    resume_run(args.run, checkpoint=args.checkpoint, end=args.end, threads=args.threads,
               progress=not args.quiet, quiet=args.quiet)
    return EXIT_OK


def _cmd_compare(args) -> int:
    models = [m.strip() for m in args.models.split(",") if m.strip()]
    bad = [m for m in models if m not in frameworks.SOLID]
    if bad or not models:
        raise CaseError("--models", None, args.models,
                        f"must be a comma list of {', '.join(frameworks.SOLID)}")
    case = load_case(args.case).with_overrides(end=args.end)
    out = Path(args.out) if args.out else Path("runs") / f"{case.name}_compare"
    result = compare(case, models, out, threads=args.threads, progress=not args.quiet,
                     quiet=args.quiet)
    print(format_table(result))
    print(f"demps: wrote {result['figure']}")
    return EXIT_OK


def _cmd_plot(args) -> int:
    if args.probes:
        written = plot_probes(args.run, out_dir=args.out)
        print(f"demps: wrote {', '.join(str(p) for p in written)}")
        return EXIT_OK
    if args.contacts:
        return _plot_contacts(args)
    if args.movie:
        mp4 = movie_run(args.run, color=args.color, frames=args.frames, out_dir=args.out,
                        fps=args.fps)
        print(f"demps: wrote {mp4}")
        return EXIT_OK
    written = plot_run(args.run, color=args.color, frames=args.frames, out_dir=args.out)
    if written:
        print(f"demps: wrote {len(written)} PNG file(s) to {written[0].parent}")
    return EXIT_OK


def _plot_contacts(args) -> int:
    run_dir, _ = find_frames(args.run)
    if args.times:
        try:
            times = [float(t) for t in args.times.split(",")]
        except ValueError:
            raise CaseError("--times", None, args.times, "must be a comma list of times "
                            "in s") from None
    else:
        try:
            rows = read_solid_metrics(run_dir)
            t0 = impact_time(rows)
            times = [t0 + a for a in AFTER_IMPACT if t0 + a <= rows[-1]["time"] + 1e-9] or None
        except (FileNotFoundError, ValueError):
            times = None
    out = Path(args.out) if args.out else run_dir / "plots"
    out.mkdir(parents=True, exist_ok=True)
    png = contacts_figure(run_dir, times, out / "contacts.png")
    print(f"demps: wrote {png}")
    return EXIT_OK


def _cmd_validate(args) -> int:
    schemes = [x.strip() for x in args.schemes.split(",") if x.strip()]
    doc = Path(args.doc)
    if args.name in ("hydrostatic", "all"):
        results = []
        for path in ("cases/hydrostatic_2d.toml", "cases/hydrostatic_3d.toml"):
            for scheme in schemes:
                case = hydrostatic.with_scheme(load_case(path).with_overrides(end=args.end), scheme)
                res = hydrostatic.measure(case, threads=args.threads)
                hydrostatic.plot(res, args.out)
                results.append(res)
                print(f"demps: {res.case} ({scheme}): pressure L2 error {100 * res.rel_l2_error:.2f} %, "
                      f"bottom {res.bottom_pressure_ratio:.3f}, rms speed {res.max_rms_speed:.3f} m/s")
        dam_break.write_section(doc, "hydrostatic", hydrostatic.table(results))
    if args.name in ("rest", "all"):
        results = []
        for scheme in schemes:
            case = hydrostatic.with_scheme(
                load_case("cases/hydrostatic_2d.toml").with_overrides(end=args.end or 20.0), scheme)
            res = hydrostatic.rest(case, threads=args.threads)
            results.append(res)
            print(f"demps: at rest ({scheme}): largest speed {max(res.max_speed):.3f} m/s, "
                  f"wall passes {res.wall_passes}")
        hydrostatic.rest_plot(results, args.out)
        dam_break.write_section(doc, "rest", hydrostatic.rest_table(results))
    if args.name in ("pressure_noise", "all"):
        end = args.end or pressure_noise.END
        results = []
        for label, scheme in pressure_noise.variants():
            for dt in pressure_noise.TIME_STEPS:
                case = pressure_noise.still_tank("cases/hydrostatic_2d.toml", scheme, dt, end)
                res = pressure_noise.measure(case, label, settle=end / 2, threads=args.threads)
                results.append(res)
                print(f"demps: pressure noise ({label}, dt = {dt:g} s): p <= 0 {100 * res.nonpositive_fraction:.2f} %, "
                      f"step mean within {100 * res.mean_max_deviation:.1f} % of rho g h")
        dam_break.write_section(doc, "pressure_noise", pressure_noise.table(results))
    if args.name in ("dam_break", "all"):
        results = []
        for n in _resolutions(args.resolutions or "25,50,100"):
            for scheme in schemes:
                case = dam_break.case_for("cases/dam_break.toml", scheme, n, end=0.6)
                res = dam_break.measure(case, threads=args.threads)
                results.append(res)
                print(f"demps: dam break ({scheme}, a/l0 = {n}): front deviation "
                      f"{100 * res.front_mean_deviation:.1f} %, wall passes {res.wall_passes}")
        dam_break.plot(results, args.out)
        dam_break.write_section(doc, "dam_break", dam_break.table(results))
    if args.name in ("pressure", "all"):
        results = []
        # --resolutions are a/l0 of the dam break under "all", H/l0 here only
        # when asked for by name.
        given = args.resolutions if args.name == "pressure" else None
        for n in _resolutions(given or "30,60"):
            for scheme in schemes:
                case = pressure.case_for("cases/lobovsky_dam_break.toml", scheme, n)
                res = pressure.measure(case, threads=args.threads)
                results.append(res)
                for s in res.sensors:
                    print(f"demps: wall pressure ({scheme}, H/l0 = {n}), sensor {s.sensor[1:]}: "
                          f"impact T {s.impact:.3f} ({s.impact_measured:.3f} measured), peak "
                          f"{s.peak:.2f} ({s.peak_measured:.2f}), plateau {s.plateau:.3f} "
                          f"({s.plateau_measured:.3f}), exact zeros while wet "
                          f"{100 * s.zero_average:.1f} %")
        pressure.plot(results, args.out)
        dam_break.write_section(doc, "pressure", pressure.table(results))
        for line in pressure.misses(results):
            print(f"demps: target missed: {line}")
    if args.name in ("solids", "all"):
        results = []
        for scheme in schemes:
            for build, sizes, kw in ((solids.falling_case, solids.FALLING_L0, [{}]),
                                     (solids.floating_case, solids.FLOATING_L0,
                                      [{"gap": 0}, {"gap": 1}])):
                for fine, l0 in enumerate(sizes[:1] if args.coarse else sizes):
                    # A block on the floor does not move (docs/physics.md
                    # §16.3): its start is shown at the coarse size only.
                    for k in [k for k in kw if not (fine and k.get("gap") == 0)]:
                        case, setup = build(l0, scheme, **k)
                        res = solids.measure(case, setup, threads=args.threads)
                        results.append(res)
                        print(f"demps: {solids.summary(res)}")
        solids.plot(results, args.out)
        dam_break.write_section(doc, "solids", solids.table(results))
    print(f"demps: wrote figures to {args.out} and tables to {doc}")
    return EXIT_OK


def _resolutions(text: str) -> list[int]:
    try:
        return [int(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise CaseError("--resolutions", None, text, "must be a comma list of integers") from None


def _cmd_info(args) -> int:
    sys.stdout.write(summary(args.run))
    return EXIT_OK


def _cmd_show_defaults(args) -> int:
    sys.stdout.write(defaults_toml(args.scheme, args.dim))
    return EXIT_OK


def _fail(msg: str, code: int, debug: bool) -> int:
    if debug:
        traceback.print_exc()
    print(f"demps: error: {msg}", file=sys.stderr)
    return code


def main(argv: list[str] | None = None) -> int:
    """Entry point of the `demps` script; returns the exit code."""
    args = build_parser().parse_args(argv)
    debug = getattr(args, "debug", False)
    try:
        return args.func(args)
    except KeyboardInterrupt as e:
        run = getattr(e, "run_dir", None)  # set by the run loop once it checkpointed
        hint = f"; checkpoint written, continue with `demps resume {run}`" if run else ""
        print(f"demps: interrupted{hint}", file=sys.stderr)
        return EXIT_INTERRUPTED
    except (CaseError, CheckpointError, RunDirError) as e:
        return _fail(str(e), EXIT_INPUT, debug)
    except CoreNotBuiltError as e:
        return _fail(str(e), EXIT_FAILURE, debug)
    except OSError as e:  # missing case file or run, unwritable output directory
        msg = f"{e.strerror}: {e.filename}" if e.filename and e.strerror else str(e)
        return _fail(msg, EXIT_INPUT, debug)
    except Exception as e:  # noqa: BLE001 - the CLI must not print tracebacks
        if is_simulation_error(e):
            where = getattr(e, "failure_json", None)
            return _fail(f"simulation failed: {e}" + (f" (details: {where})" if where else ""),
                         EXIT_FAILURE, debug)
        if isinstance(e, ValueError) and args.command == "plot":
            return _fail(str(e), EXIT_INPUT, debug)
        return _fail(f"{type(e).__name__}: {e} (run with --debug for the traceback)",
                     EXIT_FAILURE, debug)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
