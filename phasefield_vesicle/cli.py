"""Command line: ``phasefield-vesicle {run, plan, info, plot, check, movie, export,
snapshot, sweep} ...``.

Errors in the input (config, arguments, result files) print one line and exit 2; a run
that fails (blow-up, repeated rejection) exits 3 and keeps its last checkpoint; SIGINT
(Ctrl-C) and SIGTERM end a run between steps with its checkpoint and summary written,
one line naming ``--resume`` and exit 130 / 143. Nothing prints a traceback: an
operating-system error (a path that cannot be read or written) is one line and exit 2,
an unexpected internal error one line and exit 1 (set ``PHASEFIELD_VESICLE_TRACEBACK=1``
to see the traceback).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import re
import signal
import sys
import time
import warnings
from pathlib import Path

import numpy as np

from .config import builtin_config, load_scene, scene_path, shipped_scenes
from .errors import Interrupted, UsageError, VesicleError, printable
from .io.layout import MESH_FORMATS
from .signals import signals_raise

PROG = "phasefield-vesicle"


def default_run_dir(name: str) -> Path:
    """``runs/<name>`` with the scene name made a single safe path component: every
    character but letters, digits, ``.``, ``_`` and ``-`` becomes ``_`` and leading dots
    are dropped, so no separator, ``..``, absolute path or empty name leaves ``runs/``."""
    safe = re.sub(r"[^\w.-]", "_", name, flags=re.ASCII).lstrip(".")[:100]
    if not safe.strip("_"):
        raise UsageError(f"the scene name {name!r} gives no directory name; give --out DIR")
    return Path("runs") / safe


def _scene(args):
    config = builtin_config("default") if args.config is None else scene_path(args.config)
    return load_scene(config, args.set or ())


def cmd_run(args) -> int:
    try:
        return _run(args)
    except (Interrupted, KeyboardInterrupt) as err:  # outside the time loop
        if getattr(err, "detailed", False):
            raise
        out = args.resume or args.out
        signum = getattr(err, "signum", signal.SIGINT)
        raise Interrupted(signum, f"interrupted by {signal.Signals(signum).name}: "
                          f"{_left_in(Path(out) if out else None)}") from None


def _left_in(directory: Path | None) -> str:
    """What a run interrupted outside its time loop leaves, and what to do next."""
    reason = None
    with contextlib.suppress(OSError, ValueError, AttributeError, TypeError):
        reason = json.loads((directory / "summary.json").read_text()).get("stop_reason")
    if isinstance(reason, str) and not reason.startswith(("failed", "interrupted")):
        return f"the result in {directory} is complete ({reason})"
    if directory is not None and (directory / "result.h5").exists():
        return f"resume with '{PROG} run --resume {directory}'"
    return "nothing was recorded; run it again"


def _run(args) -> int:
    from .run import resume_run, run

    if args.resume:
        if args.config or args.out or args.overwrite:
            raise UsageError("--resume DIR takes no config, --out or --overwrite (the scene "
                             "is in DIR; --set may change its stop rules)")
        from .io.results import check_resumable, load_result

        check_resumable(load_result(args.resume))
        print(f"{PROG}: resuming {args.resume}", file=sys.stderr)
        print(format_summary(resume_run(args.resume, progress=False if args.quiet else None,
                                        overrides=args.set or ())))
        return 0
    scene = _scene(args)
    out = Path(args.out) if args.out else default_run_dir(scene.name)
    print(f"{PROG}: running scene '{scene.name}' ({scene.scene.model}, "
          f"{scene.scene.geometry}) -> {out}", file=sys.stderr)
    summary = run(scene, out, progress=False if args.quiet else None,
                  overwrite=args.overwrite)
    print(format_summary(summary))
    return 0


def cmd_plan(args) -> int:
    from .plan import describe

    print(describe(_scene(args)))
    return 0


def cmd_info(args) -> int:
    from .io.results import load_result

    res = load_result(args.dir)
    if args.json:
        print(json.dumps(res.summary, indent=2))
        return 0
    print(f"result {res.path}")
    print(f"  model {res.attrs.get('model')}, geometry {res.attrs.get('geometry')}, "
          f"fields {res.attrs.get('fields', '-')}")
    if res.grid:
        print(f"  grid {res.grid.get('cells')} cells, box {res.grid.get('box')}")
    if len(res.snapshot_t):
        print(f"  {len(res.snapshot_t)} snapshots, t = {res.snapshot_t[0]:.4g} .. "
              f"{res.snapshot_t[-1]:.4g}")
    if res.summary:
        print(format_summary(res.summary))
    else:
        print("  no summary.json (the run did not finish)")
    return 0


def cmd_plot(args) -> int:
    from .viz.plots import plot_result, plot_snapshots

    if args.snapshots:
        out = plot_snapshots(args.dir, args.snapshots, args.out)
    else:
        out = plot_result(args.dir, args.out)
    print(out)
    return 0


def cmd_movie(args) -> int:
    from .viz.movie import make_movie

    source = Path(args.dir)
    if source.suffix == ".toml" and not source.is_dir():  # a scene: run it first
        from .run import run

        scene = load_scene(source, args.set or ())
        if scene.scene.model == "sharp":
            raise UsageError(f"{source}: a sharp-model scene has no time series of fields; "
                             "movies are made from phase-field scenes")
        source = Path(args.run_dir) if args.run_dir else default_run_dir(scene.name)
        print(f"{PROG}: running scene '{scene.name}' -> {source}", file=sys.stderr)
        run(scene, source, progress=False if args.quiet else None, overwrite=args.overwrite)
    elif args.set or args.run_dir or args.overwrite:
        raise UsageError("--set, --run-dir and --overwrite apply only to a scene file "
                         "(CONFIG.toml)")
    out = make_movie(source, args.out, fps=args.fps, max_frames=args.frames, dpi=args.dpi,
                     progress=not args.quiet)
    print(out)
    return 0


def cmd_export(args) -> int:
    from .io.export import export_surface
    from .io.results import load_result

    result = load_result(args.dir)
    fmt = args.format or (Path(args.out).suffix.lstrip(".").lower() if args.out else "vtp")
    out = Path(args.out) if args.out else Path(args.dir) / (
        "surface" + ("" if args.snapshot is None else f"-{args.snapshot}") + f".{fmt}")
    if out.suffix.lstrip(".").lower() != fmt:
        raise UsageError(f"--out {out}: the name must end in .{fmt} (--format)")
    print(export_surface(result, out, snapshot=args.snapshot))
    return 0


def cmd_snapshot(args) -> int:
    from .regression import DEFAULT_DIR, make_snapshot

    for path in make_snapshot(scene_path(args.config), args.set or (), args.dir or DEFAULT_DIR,
                              steps=args.steps, update=args.update):
        print(path)
    return 0

def cmd_check(args) -> int:
    """Jump conditions at the phase boundaries (analysis/jumps.py): exit 0 if all pass,
    1 if one fails, 4 if the state cannot decide one; --refine certifies by refinement."""
    from .check import check_result
    from .io.atomic import _jsonable

    if args.refine:
        from .certify import certify, level_factors

        if args.time is not None or args.snapshot is not None:
            raise UsageError("--refine certifies the final state; it takes no --time or "
                             "--snapshot")
        if args.levels < 2:
            raise UsageError(f"--levels {args.levels}: refinement needs at least 2 levels")
        if args.spacing is not None and not 1.0 < args.spacing <= 3.0:
            raise UsageError(f"--spacing {args.spacing:g}: allowed 1 < S <= 3 (cells of the "
                             "finest width, times S)")
        if not 1.0 <= args.h_exponent <= 2.0:
            raise UsageError(f"--h-exponent {args.h_exponent:g}: allowed 1 <= P <= 2 (the "
                             "cells of a level grow as w^-P)")
        cert = certify(args.dir, factors=level_factors(args.levels), band=args.band,
                       progress=not args.json, spacing=args.spacing,
                       h_exponent=args.h_exponent)
        from .viz.certificate import plot_certificate

        png = plot_certificate(cert.to_dict(), Path(args.dir) / "refine" / "certificate.png")
        print(json.dumps(_jsonable(cert.to_dict()), indent=2) if args.json else
              f"{cert.table()}\n  figure: {png}")
        return cert.exit_code

    if args.spacing is not None or args.h_exponent != 1.0:
        flag = "--spacing" if args.spacing is not None else "--h-exponent"
        raise UsageError(f"{flag} sets the levels of --refine; give both")
    report = check_result(args.dir, time=args.time, snapshot=args.snapshot, band=args.band,
                          points=args.points)  # fmt: skip
    if args.json:
        print(json.dumps(_jsonable(report.to_dict()), indent=2))
    else:
        print(report.table())
    return report.exit_code


def cmd_sweep(args) -> int:
    """Run a sweep file (``sweep SWEEP.toml``) or draw a sweep's diagram (``sweep plot DIR``)."""
    if args.target == "plot":
        from .viz.diagram import plot_sweep

        if not args.dir or args.plot:
            raise UsageError("sweep plot DIR [--out PNG] draws a finished sweep (--plot "
                             "belongs to a sweep run)")
        print(plot_sweep(args.dir, args.out))
        return 0
    if args.dir:
        raise UsageError(f"sweep takes one sweep file, got also '{args.dir}' (to draw a "
                         "sweep: sweep plot DIR)")
    from .sweep import DaskEngine, LocalEngine, load_sweep, run_sweep

    sweep = load_sweep(args.target)
    if args.scheduler and args.scheduler_file:
        raise UsageError("give --scheduler or --scheduler-file, not both")
    if args.scheduler or args.scheduler_file:
        engine = DaskEngine.connect(args.scheduler, args.scheduler_file)
    else:
        if args.workers is not None and args.workers < 1:
            raise UsageError(f"--workers: expected 1 or more, got {args.workers}")
        engine = LocalEngine(args.workers)
    out = Path(args.out) if args.out else Path("runs") / sweep.name
    print(f"{PROG}: sweep '{sweep.name}' ({sweep.model}, {len(sweep.points)} points in "
          f"{len(sweep.tasks())} tasks) on {engine.label} -> {out}", file=sys.stderr)
    result = run_sweep(sweep, out, engine, progress=not args.quiet)
    print(format_summary({k: v for k, v in result.items() if k != "lost"}))
    print(f"  table                    {out / 'table.csv'}")
    if args.plot:
        from .viz.diagram import plot_sweep

        print(f"  diagram                  {plot_sweep(out, args.plot)}")
    if result["lost"]:
        print(f"{PROG}: error: {len(result['lost'])} tasks were not computed (first: "
              f"{result['lost'][0]}); run the sweep again to compute them", file=sys.stderr)
        return 3
    return 0


def format_summary(summary: dict) -> str:
    """The summary as aligned 'key  value' lines."""
    lines = []
    for key, value in summary.items():
        if isinstance(value, float):
            value = f"{value:.8g}"
        elif isinstance(value, dict):
            value = ", ".join(
                f"{k} {v:.6g}" if isinstance(v, float) else f"{k} {v}" for k, v in value.items()
            )
        lines.append(f"  {key:<24} {value}")
    return "\n".join(lines)


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=PROG, description="Phase-field and sharp-interface "
                                "simulator of lipid vesicles (units: R0, k; see docs).")
    sub = p.add_subparsers(dest="command", required=True)

    p.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    p.epilog = "shipped scenes (usable by name): " + ", ".join(shipped_scenes())

    def scene_args(sp):
        sp.add_argument("config", nargs="?", help="scene TOML, or the name of a shipped "
                        "scene (default: the shipped default)")
        sp.add_argument("--set", action="append", metavar="SECTION.KEY=VALUE",
                        help="override a key (repeatable)")

    r = sub.add_parser("run", help="run a scene and write DIR/result.h5, DIR/summary.json")
    scene_args(r)
    r.add_argument("--out", help="result directory (default: runs/<scene name>)")
    r.add_argument("--quiet", action="store_true", help="no progress line")
    r.add_argument("--resume", metavar="DIR", help="continue the run in DIR: an interrupted "
                   "one as it was, a finished one with new stop rules given by --set "
                   "dynamics.max_steps|t_end|wall_limit|tolerance=... (and output keys)")
    r.add_argument("--overwrite", action="store_true",
                   help="replace the result in --out DIR (otherwise that is refused)")
    r.set_defaults(func=cmd_run)

    pl = sub.add_parser("plan", help="print what a scene will build, and its cost")
    scene_args(pl)
    pl.set_defaults(func=cmd_plan)

    i = sub.add_parser("info", help="print the summary of a result directory")
    i.add_argument("dir")
    i.add_argument("--json", action="store_true")
    i.set_defaults(func=cmd_info)

    pt = sub.add_parser("plot", help="save a PNG of the final shape and the energy")
    pt.add_argument("dir")
    pt.add_argument("--out", help="PNG path (default: DIR/shape.png, DIR/snapshots.png)")
    pt.add_argument("--snapshots", type=int, metavar="N",
                    help="instead: N stored snapshots side by side, evenly in time")
    pt.set_defaults(func=cmd_plot)

    mv = sub.add_parser("movie", help="make a movie (mp4 or gif) of a stored run, or run a "
                        "scene and make its movie")
    mv.add_argument("dir", metavar="DIR|CONFIG.toml",
                    help="a result directory, or a scene file to run first")
    mv.add_argument("--run-dir", help="with CONFIG.toml: where to run it (default: "
                    "runs/<scene name>)")
    mv.add_argument("--set", action="append", metavar="SECTION.KEY=VALUE",
                    help="with CONFIG.toml: override a key (repeatable)")
    mv.add_argument("--quiet", action="store_true", help="no progress line")
    mv.add_argument("--overwrite", action="store_true",
                    help="with CONFIG.toml: replace a result already in the run directory")
    mv.add_argument("--out", help="FILE.mp4 or FILE.gif (default: DIR/movie.mp4, or "
                    "DIR/movie.gif without the 'movie' extra)")
    mv.add_argument("--fps", type=int, default=12, help="frames per second (default 12)")
    mv.add_argument("--frames", type=int, default=80,
                    help="at most this many frames, evenly spread over the snapshots")
    mv.add_argument("--dpi", type=int, default=90, help="resolution (default 90)")
    mv.set_defaults(func=cmd_movie)

    ex = sub.add_parser("export", help="write the phi = 0 surface of a stored state as a mesh "
                        "(mean curvature and composition per vertex)")
    ex.add_argument("dir", help="result directory")
    ex.add_argument("--format", choices=MESH_FORMATS,
                    help="mesh format (default: --out's suffix, or vtp; stl and obj carry no "
                    "vertex data)")
    ex.add_argument("--snapshot", type=int, metavar="N",
                    help="snapshot N (negative from the end; default: the final state)")
    ex.add_argument("--out", help="mesh file (default: DIR/surface[-N].FORMAT)")
    ex.set_defaults(func=cmd_export)

    sn = sub.add_parser("snapshot", help="store a regression snapshot of a brief run of a "
                        "scene (tests/regression/snapshots/NAME.json, .npz)")
    sn.add_argument("config", help="scene TOML, or the name of a shipped scene")
    sn.add_argument("--set", action="append", metavar="SECTION.KEY=VALUE",
                    help="override a key (repeatable; stored in the snapshot)")
    sn.add_argument("--dir", help="where to store it (default: tests/regression/snapshots)")
    sn.add_argument("--steps", type=int, default=10, help="accepted steps of the brief run")
    sn.add_argument("--update", action="store_true", help="replace an existing snapshot "
                    "(otherwise refused, naming the figures that would change)")
    sn.set_defaults(func=cmd_snapshot)

    ck = sub.add_parser("check", help="check a stored state against the jump conditions "
                        "at its phase boundaries (eq. 52-54); exit 0 if all pass, 1 if one "
                        "fails, 4 if the state cannot decide one (the reason is printed)")
    ck.add_argument("dir")
    when = ck.add_mutually_exclusive_group()
    when.add_argument("--time", type=float, help="the stored snapshot nearest this time")
    when.add_argument("--snapshot", type=int, metavar="N",
                      help="snapshot N (negative from the end; sharp: continuation point)")
    ck.add_argument("--band", type=float, help="excluded band |x| < BAND around a boundary "
                    "(default 3 max(eps, xi); 0 for sharp results)")
    ck.add_argument("--points", type=int, default=24,
                    help="3D: stations along the boundary curve (default 24)")
    ck.add_argument("--refine", action="store_true",
                    help="certify the final state: relax it again at (eps, xi) / sqrt2 and "
                    "/ 2 (same eps / h, warm start; kept in DIR/refine/), check each level "
                    "and measure each residual's order (axisymmetric two-phase scenes: also "
                    "that of its bound by the sharp solution, DIR/refine/sharp; "
                    "docs/theory.md) and draw DIR/refine/certificate.png; exit 0 certified, "
                    "1 FAIL, 4 unresolvable")
    ck.add_argument("--levels", type=int, default=3, metavar="N",
                    help="with --refine: N levels, (eps, xi) x 2^(-i/2) for i = 0 .. N - 1 "
                    "(default 3; a neck or curvature radius below 4 eps at eps / 2 needs "
                    "more)")
    ck.add_argument("--spacing", type=float, metavar="S",
                    help="with --refine: one more level, the finest width on S times its "
                    "cells (eps / h times S, e.g. 1.5): a residual that stalls at fixed "
                    "eps / h and falls there is the grid's floor (docs/theory.md)")
    ck.add_argument("--h-exponent", type=float, default=1.0, metavar="P",
                    help="with --refine: the levels' cells grow as w^-P, 1 <= P <= 2 "
                    "(default 1: the same eps / h); P = 1.5 lets the grid's O((h / eps)^2) "
                    "part fall like w, at 2.8 x the cells a level in 2D instead of 2 x "
                    "(docs/theory.md)")
    ck.add_argument("--json", action="store_true", help="the same as JSON")
    ck.set_defaults(func=cmd_check)

    sw = sub.add_parser("sweep", help="run a sweep over scene keys (SWEEP.toml; docs/sweeps.md), "
                        "or draw a finished one: sweep plot DIR")
    sw.add_argument("target", metavar="SWEEP.toml|plot",
                    help="a sweep file, or 'plot' followed by a sweep directory")
    sw.add_argument("dir", nargs="?", metavar="DIR", help="with 'plot': the sweep directory")
    sw.add_argument("--out", help="sweep: output directory (default: runs/<sweep name>); "
                    "plot: PNG path (default: DIR/diagram.png)")
    sw.add_argument("--workers", type=int, metavar="N",
                    help="local worker processes (default: all cores)")
    sw.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                    help="run the tasks on this Dask scheduler instead")
    sw.add_argument("--scheduler-file", metavar="FILE",
                    help="run the tasks on the Dask scheduler this file describes")
    sw.add_argument("--plot", metavar="PNG", help="sweep: draw the diagram there when done")
    sw.add_argument("--quiet", action="store_true", help="no progress line")
    sw.set_defaults(func=cmd_sweep)
    return p


def _version() -> str:
    from . import __version__

    return __version__


def _check_arguments(args: argparse.Namespace) -> None:
    """Paths and overrides are text: a NUL character (possible in-process) is refused."""
    for name, value in vars(args).items():
        for v in value if isinstance(value, list) else [value]:
            if isinstance(v, str) and "\0" in v:
                raise UsageError(f"argument {name}: contains a NUL character")


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        _check_arguments(args)
        with warnings.catch_warnings(), np.errstate(all="ignore"), signals_raise():
            # a result is checked for NaN and inf: numpy's warnings would only precede
            # the one error line
            warnings.simplefilter("ignore", RuntimeWarning)
            return args.func(args)
    except Interrupted as err:
        print(f"{PROG}: {printable(str(err))}", file=sys.stderr)
        return err.exit_code
    except VesicleError as err:
        print(f"{PROG}: error: {printable(str(err))}", file=sys.stderr)
        return err.exit_code
    except BrokenPipeError:  # the reader went away (``info DIR | head``): nothing to say
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except KeyboardInterrupt:
        print(f"\n{PROG}: interrupted; the last checkpoint is kept", file=sys.stderr)
        time.sleep(0)
        return 130
    except OSError as err:  # a path the command was given cannot be read or written
        where = f"{err.filename}: " if err.filename else ""
        print(f"{PROG}: error: {printable(f'{where}{err.strerror or err}')}", file=sys.stderr)
        return 2
    except MemoryError:
        print(f"{PROG}: error: out of memory (reduce grid.cells)", file=sys.stderr)
        return 2
    except Exception as err:
        if os.environ.get("PHASEFIELD_VESICLE_TRACEBACK"):
            raise
        text = " ".join(str(err).split())
        print(f"{PROG}: internal error: {type(err).__name__}: {text[:300]} (please report "
              "it; PHASEFIELD_VESICLE_TRACEBACK=1 shows the traceback)", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
