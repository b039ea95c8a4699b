"""Command line: ``phasefield-vesicle {run, plan, info, plot, check, movie, snapshot} ...``.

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

from .config import builtin_config, load_scene
from .errors import Interrupted, UsageError, VesicleError, printable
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
    config = builtin_config("default") if args.config is None else args.config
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
        if args.config or args.set:
            raise UsageError("--resume DIR takes no config and no --set (the scene is in DIR)")
        from .io.results import check_resumable, load_result

        check_resumable(load_result(args.resume))
        print(f"{PROG}: resuming {args.resume}", file=sys.stderr)
        print(format_summary(resume_run(args.resume, progress=False if args.quiet else None)))
        return 0
    scene = _scene(args)
    out = Path(args.out) if args.out else default_run_dir(scene.name)
    print(f"{PROG}: running scene '{scene.name}' ({scene.scene.model}, "
          f"{scene.scene.geometry}) -> {out}", file=sys.stderr)
    summary = run(scene, out, progress=False if args.quiet else None)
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
        run(scene, source, progress=False if args.quiet else None)
    elif args.set or args.run_dir:
        raise UsageError("--set and --run-dir apply only to a scene file (CONFIG.toml)")
    out = make_movie(source, args.out, fps=args.fps, max_frames=args.frames, dpi=args.dpi)
    print(out)
    return 0


def cmd_snapshot(args) -> int:
    from .io.snapshots import DEFAULT_DIR, make_snapshot

    for path in make_snapshot(args.config, args.set or (), args.dir or DEFAULT_DIR,
                              steps=args.steps):
        print(path)
    return 0

def cmd_check(args) -> int:
    """Jump conditions at the phase boundaries (analysis/jumps.py): 0 if all pass."""
    from .analysis.jumps import check_result
    from .io.atomic import _jsonable

    report = check_result(args.dir, time=args.time, snapshot=args.snapshot, band=args.band,
                          points=args.points)  # fmt: skip
    if args.json:
        print(json.dumps(_jsonable(report.to_dict()), indent=2))
    else:
        print(report.table())
    return 0 if report.passed else 1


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

    def scene_args(sp):
        sp.add_argument("config", nargs="?", help="scene TOML (default: the shipped default)")
        sp.add_argument("--set", action="append", metavar="SECTION.KEY=VALUE",
                        help="override a key (repeatable)")

    r = sub.add_parser("run", help="run a scene and write DIR/result.h5, DIR/summary.json")
    scene_args(r)
    r.add_argument("--out", help="result directory (default: runs/<scene name>)")
    r.add_argument("--quiet", action="store_true", help="no progress line")
    r.add_argument("--resume", metavar="DIR", help="continue the interrupted run in DIR")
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
    mv.add_argument("--out", help="FILE.mp4 or FILE.gif (default: DIR/movie.mp4, or "
                    "DIR/movie.gif without the 'movie' extra)")
    mv.add_argument("--fps", type=int, default=12, help="frames per second (default 12)")
    mv.add_argument("--frames", type=int, default=80,
                    help="at most this many frames, evenly spread over the snapshots")
    mv.add_argument("--dpi", type=int, default=90, help="resolution (default 90)")
    mv.set_defaults(func=cmd_movie)

    sn = sub.add_parser("snapshot", help="store a regression snapshot of a brief run of a "
                        "scene (tests/regression/snapshots/NAME.json, .npz)")
    sn.add_argument("config", help="scene TOML")
    sn.add_argument("--set", action="append", metavar="SECTION.KEY=VALUE",
                    help="override a key (repeatable; stored in the snapshot)")
    sn.add_argument("--dir", help="where to store it (default: tests/regression/snapshots)")
    sn.add_argument("--steps", type=int, default=10, help="accepted steps of the brief run")
    sn.set_defaults(func=cmd_snapshot)

    ck = sub.add_parser("check", help="check a stored state against the jump conditions "
                        "at its phase boundaries (eq. 52-54); exit 0 if all pass, 1 if not")
    ck.add_argument("dir")
    when = ck.add_mutually_exclusive_group()
    when.add_argument("--time", type=float, help="the stored snapshot nearest this time")
    when.add_argument("--snapshot", type=int, metavar="N",
                      help="snapshot N (negative from the end; sharp: continuation point)")
    ck.add_argument("--band", type=float, help="excluded band |x| < BAND around a boundary "
                    "(default 3 max(eps, xi); 0 for sharp results)")
    ck.add_argument("--points", type=int, default=24,
                    help="3D: stations along the boundary curve (default 24)")
    ck.add_argument("--json", action="store_true", help="the same as JSON")
    ck.set_defaults(func=cmd_check)
    return p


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
