"""Fuzz benchmark: generated scene files, overrides and damaged result directories
through the command line (issue 17).

Every trial is one command of ``cli.main`` in-process (``plan`` or a 2-step ``run`` of a
generated scene; ``plan`` with generated ``--set`` overrides; ``info``, ``run --resume``,
``check``, ``plot`` or ``movie`` of a damaged copy of a finished run), and every
``--every``-th trial is repeated in a subprocess (a hang there: more than 10 s beyond
20 s of start-up, which a loaded machine can take). Damage of raw bytes
anywhere in ``result.h5`` (2 % of the damaged results) runs by subprocess only: it can
send libhdf5 itself into a long loop, which only a timeout can end. A trial fails if it
exits 1 (internal error), prints a traceback or more than one error line, raises out of
``cli.main``, or takes longer than 10 s in-process. Writes
``benchmarks/results/fuzz.json``.

    python benchmarks/fuzz.py [--trials 10000] [--every 100] [--seed N]

Generated scenes keep grids small (at most 12,000 cells): a valid large grid is work,
not a fault, and would only make the benchmark slow.
"""

from __future__ import annotations

import argparse
import contextlib
import faulthandler
import io
import json
import math
import os
import random
import shutil
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

import h5py
import numpy as np
from common import RESULTS, machine

from phasefield_vesicle import cli
from phasefield_vesicle.config import SECTIONS, _toml_value
from phasefield_vesicle.run import run

ROOT = Path(__file__).resolve().parents[1]
LIMIT = 10.0
BASE = {
    "scene": {"name": "fuzz"},
    "membrane": {"initial": "prolate", "reduced_volume": 0.9},
    "grid": {"cells": [25, 64], "box": [1.5, 3.84], "interface_width": 0.12},
    "dynamics": {"max_steps": 2},
    "output": {"progress": False},
}
KEYS = {name: list(cls.__dataclass_fields__) for name, cls in SECTIONS.items()}
WORDS = ["sphere", "prolate", "oblate", "cap", "random", "imex", "explicit", "3d",
         "axisymmetric", "sharp", "phase-field", "RK222", "jacobian", "stop", "continue"]


# --------------------------------------------------------------------------- values


def text(rng: random.Random) -> str:
    alphabets = ["abc xyz_-./", "\x00\x01\x07\t\n\r\x1b\x7f", "äöü☃€𝔘\u202e\ufeff",
                 "$\\{}[]\"'#="]
    pool = "".join(rng.sample(alphabets, rng.randint(1, len(alphabets))))
    return "".join(rng.choice(pool) for _ in range(rng.choice([0, 1, 3, 8, 40, 300])))


def number(rng: random.Random):
    return rng.choice([
        lambda: rng.randint(-5, 300),
        lambda: rng.uniform(-2, 2),
        lambda: rng.choice([math.nan, math.inf, -math.inf, 0.0, -0.0, 1e-300, 1e300]),
        lambda: rng.choice([1, -1]) * 10 ** rng.randint(18, 400),
        lambda: rng.uniform(0, 1),
    ])()


class Deep:
    """An array or inline table nested ``n`` deep (written without recursion)."""

    def __init__(self, n: int, table: bool):
        self.n, self.table = n, table

    def toml(self) -> str:
        if self.table:
            return "{a = " * self.n + "1" + "}" * self.n
        return "[" * self.n + "1" + "]" * self.n


def value(rng: random.Random, depth: int = 0):
    kind = rng.random()
    if kind < 0.35:
        return number(rng)
    if kind < 0.5:
        return rng.choice(WORDS) if rng.random() < 0.5 else text(rng)
    if kind < 0.55:
        return rng.random() < 0.5
    if kind < 0.75 and depth < 3:
        return [value(rng, depth + 1) for _ in range(rng.choice([0, 1, 2, 3, 5]))]
    if kind < 0.8 and depth < 3:
        return {text(rng) or "k": value(rng, depth + 1) for _ in range(rng.randint(0, 2))}
    if kind < 0.85:
        return Deep(rng.choice([5, 9, 50, 300, 1000, 1500]), rng.random() < 0.5)
    return [rng.randint(2, 80) for _ in range(rng.randint(1, 4))]


def toml_key(k: str) -> str:
    return k if k and all(c.isalnum() or c in "-_" for c in k) else _toml_value(k)


def toml_value(v) -> str:
    if isinstance(v, Deep):
        return v.toml()
    if isinstance(v, dict):
        return "{" + ", ".join(f"{toml_key(k)} = {toml_value(x)}" for k, x in v.items()) + "}"
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, float) and not math.isfinite(v):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf")
    return _toml_value(v)


def dumps(data: dict) -> str:
    lines = [f"{toml_key(k)} = {toml_value(v)}" for k, v in data.items()
             if not isinstance(v, dict)]
    for section, table in data.items():
        if isinstance(table, dict):
            lines.append(f"[{toml_key(section)}]")
            lines.extend(f"{toml_key(k)} = {toml_value(v)}" for k, v in table.items())
    return "\n".join(lines) + "\n"


def small_grid(data: dict) -> None:
    grid = data.get("grid")
    if isinstance(grid, dict):
        cells = grid.get("cells")
        if not (isinstance(cells, list) and all(type(c) is int for c in cells)
                and math.prod(max(c, 1) for c in cells) <= 12_000):
            if isinstance(cells, list) and all(type(c) is int for c in cells):
                grid["cells"] = [25, 64]


def scene_text(rng: random.Random, brief: bool) -> str:
    """A generated scene; ``brief``: one that would run keeps to 2 steps, 2 points."""
    data = {k: dict(v) for k, v in BASE.items()}
    for _ in range(rng.randint(1, 5)):
        section = rng.choice(list(SECTIONS)) if rng.random() < 0.9 else text(rng) or "x"
        table = data.setdefault(section, {})
        if not isinstance(table, dict):
            continue
        r = rng.random()
        if r < 0.7:
            table[rng.choice(KEYS.get(section, ["name"]))] = value(rng)
        elif r < 0.8:
            table[text(rng) or "k"] = value(rng)
        elif r < 0.9:
            data.pop(section, None)
        else:
            data[section] = value(rng)
    small_grid(data)
    if brief:
        for section, k, v in (("dynamics", "max_steps", 2), ("sharp", "points", 2)):
            if isinstance(data.get(section), dict):
                data[section][k] = v
    out = dumps(data)
    if rng.random() < 0.15:  # raw damage of the text
        chars = list(out)
        for _ in range(rng.randint(1, 4)):
            i = rng.randrange(len(chars) + 1)
            chars[i:i + 1] = rng.choice(["", "[", "\x00", "=", '"', "\n", "€"])
        out = "".join(chars)
    return out


def override(rng: random.Random) -> str:
    section = rng.choice([*SECTIONS, text(rng)])
    key = rng.choice([*KEYS.get(section, ["x"]), text(rng)])
    v = value(rng)
    raw = toml_value(v) if rng.random() < 0.8 else text(rng)
    if key == "cells":
        raw = "[25, 64]" if rng.random() < 0.7 else raw
    return rng.choice([f"{section}.{key}={raw}", f"{section}{key}{raw}", f"{section}.={raw}",
                       f"{section}.{key}="])


# --------------------------------------------------------------------------- damage


def damage_h5(path: Path, rng: random.Random, raw: bool) -> str:
    """``raw``: bytes overwritten anywhere (HDF5's own metadata included); else a cut or
    a damage through h5py (attributes, groups, datasets)."""
    kind = rng.choice(["bytes", "zero"] if raw else ["truncate", "attr", "delete", "dataset"])
    if kind in ("truncate", "bytes", "zero"):
        data = bytearray(path.read_bytes())
        i = rng.randrange(len(data))
        if kind == "truncate":
            data = data[:i]
        elif kind == "bytes":
            for _ in range(rng.randint(1, 50)):
                data[rng.randrange(len(data))] = rng.randrange(256)
        else:
            data[i:i + rng.randint(1, 4096)] = bytes(min(4096, len(data) - i))
        path.write_bytes(bytes(data))
        return kind
    with h5py.File(path, "a") as f:
        groups = [f] + [f[k] for k in f if isinstance(f[k], h5py.Group)]
        g = rng.choice(groups)
        if kind == "attr" and len(g.attrs):
            k = rng.choice(list(g.attrs))
            v = value(rng)
            try:
                g.attrs[k] = v if not isinstance(v, Deep | dict) else str(v)
            except (TypeError, ValueError, OverflowError):  # what h5py cannot store
                g.attrs[k] = text(rng).replace("\0", "")
        elif kind == "delete" and len(g):
            del g[rng.choice(list(g))]
        elif kind == "dataset" and len(g):
            k = rng.choice(list(g))
            if isinstance(g[k], h5py.Dataset):
                shape = g[k].shape
                del g[k]
                new = rng.choice([np.zeros(shape), np.full(shape, np.nan), np.zeros((2, 3)),
                                  np.array([b"x"]), np.zeros(0)])
                g.create_dataset(k, data=new)
    return kind


def damage_summary(path: Path, rng: random.Random) -> str:
    kind = rng.choice(["cut", "value", "interrupted", "binary"])
    if kind == "cut":
        data = path.read_bytes()
        path.write_bytes(data[:rng.randrange(len(data) + 1)])
    elif kind == "value":
        d = json.loads(path.read_text())
        d[rng.choice(list(d))] = value(rng) if rng.random() < 0.5 else text(rng)
        path.write_text(json.dumps(d, default=str))
    elif kind == "interrupted":
        path.write_text(json.dumps({"stop_reason": rng.choice(["interrupted", "failed: x",
                                                                 "max_steps", 3, None])}))
    else:
        path.write_bytes(bytes(rng.randrange(256) for _ in range(rng.randint(0, 200))))
    return kind


# --------------------------------------------------------------------------- trials


def trial(rng: random.Random, work: Path, finished: Path) -> tuple[str, list, bool]:
    """One generated command: (what, arguments, whether to run it by subprocess only)."""
    r = rng.random()
    if r < 0.35:
        command = "plan" if rng.random() < 0.8 else "run"
        (work / "s.toml").write_text(scene_text(rng, brief=command == "run"))
        extra = ["--out", work / "out", "--quiet"] if command == "run" else []
        return f"{command} generated scene", [command, work / "s.toml", *extra], False
    if r < 0.6:
        (work / "s.toml").write_text(dumps(BASE))
        sets = [a for _ in range(rng.randint(1, 3)) for a in ("--set", override(rng))]
        return "plan --set", ["plan", work / "s.toml", *sets], False
    d = work / "run"
    shutil.copytree(finished, d)
    if rng.random() < 0.5:
        (d / "summary.json").unlink()
    raw = rng.random() < 0.02
    what = (damage_h5(d / "result.h5", rng, raw) if raw or rng.random() < 0.7 or
            not (d / "summary.json").exists() else damage_summary(d / "summary.json", rng))
    command = rng.choices(["info", "resume", "check", "plot", "movie"], [4, 4, 1, 1, 0.3])[0]
    args = {"info": ["info", d], "resume": ["run", "--resume", d, "--quiet"],
            "check": ["check", d], "plot": ["plot", d, "--out", work / "p.png"],
            "movie": ["movie", d, "--out", work / "m.gif", "--frames", 2]}[command]
    return f"{command} of a damaged result ({what})", args, raw


def in_process(args: list) -> tuple[int | str, str, float]:
    err = io.StringIO()
    start = time.monotonic()
    faulthandler.dump_traceback_later(3 * LIMIT, exit=True)  # a hang: its stack, then exit
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            code = cli.main([str(a) for a in args])
    except SystemExit as exc:  # argparse
        code = exc.code if isinstance(exc.code, int) else 2
    except BaseException as exc:  # anything that escapes main is a failure
        code = f"raised {type(exc).__name__}"
    faulthandler.cancel_dump_traceback_later()
    return code, err.getvalue(), time.monotonic() - start


def by_subprocess(args: list) -> tuple[int | str, str, float]:
    if any("\0" in str(a) for a in args):  # cannot be an argument of a process
        return in_process(args)
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg"}
    env.pop("PHASEFIELD_VESICLE_TRACEBACK", None)
    start = time.monotonic()
    try:
        p = subprocess.run([sys.executable, "-m", "phasefield_vesicle", *map(str, args)],
                           capture_output=True, text=True, env=env, timeout=LIMIT + 20)
        return p.returncode, p.stderr, time.monotonic() - start
    except subprocess.TimeoutExpired:
        return "timeout", "", time.monotonic() - start


def failure(code, stderr: str, seconds: float, startup: float = 0.0,
            check: bool = False) -> str | None:
    """Why a trial failed, or None; ``check``: exit 1 is 'a jump condition failed'."""
    errors = [ln for ln in stderr.splitlines() if "error" in ln]
    if not isinstance(code, int):
        return str(code)
    if "internal error" in stderr or (code == 1 and not check):
        return "internal error"
    if code == 1:
        return None
    if "Traceback" in stderr or "Exception ignored" in stderr:
        return "traceback"
    if code not in (0, 2, 3) and not stderr.startswith("usage"):
        return f"exit {code}"
    if code != 0 and len(errors) != 1:
        return f"{len(errors)} error lines"
    if seconds - startup > LIMIT:
        return f"hang ({seconds:.1f} s)"
    return None


def finished_run(base: Path) -> Path:
    (base / "tiny.toml").write_text(dumps({**BASE, "dynamics": {"max_steps": 3},
                                           "output": {"progress": False, "every": 1}}))
    from phasefield_vesicle.config import load_scene

    run(load_scene(base / "tiny.toml"), base / "finished")
    return base / "finished"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--trials", type=int, default=10_000)
    ap.add_argument("--every", type=int, default=100, help="subprocess every N-th trial")
    ap.add_argument("--seed", type=int, default=None)
    a = ap.parse_args()
    seed = random.SystemRandom().randrange(2**32) if a.seed is None else a.seed
    rng = random.Random(seed)
    base = Path(tempfile.mkdtemp(prefix="pv-fuzz-"))
    finished = finished_run(base)
    startup = by_subprocess(["--help"])[2]
    counts, codes, spent, failures = Counter(), Counter(), Counter(), []
    slowest = (0.0, "")
    t0 = time.monotonic()
    for i in range(a.trials):
        work = base / f"t{i}"
        work.mkdir()
        state = rng.getstate()
        what, args, raw = trial(rng, work, finished)
        kind = what.split(" (")[0] + (" (raw bytes, by subprocess)" if raw else "")
        counts[kind] += 1
        runs = [] if raw else [("in-process", in_process, 0.0)]
        if raw or i % a.every == 0:  # a subprocess's import time varies with the load
            runs.append(("subprocess", by_subprocess, 2 * LIMIT))
        for how, fn, offset in runs:
            if how == "subprocess" and not raw:  # the same damage again, on a fresh copy
                shutil.rmtree(work)
                work.mkdir()
                rng2 = random.Random()
                rng2.setstate(state)
                what, args, _ = trial(rng2, work, finished)
            code, stderr, seconds = fn(args)
            codes[f"{how} exit {code}"] += 1
            spent[f"{how}: {kind}"] += seconds
            slowest = max(slowest, (seconds - offset, f"{how}: {what}"))
            if (why := failure(code, stderr, seconds, offset, args[0] == "check")) is not None:
                failures.append({"trial": i, "how": how, "what": what, "why": why,
                                 "args": [str(x) for x in args], "stderr": stderr[-800:]})
                print(f"FAIL trial {i} ({how}, {what}): {why}\n{stderr[-800:]}")
        shutil.rmtree(work, ignore_errors=True)
        if (i + 1) % 250 == 0 or i + 1 == a.trials:  # a report so far, in case of a stop
            print(f"{i + 1} trials, {len(failures)} failures, "
                  f"{time.monotonic() - t0:.0f} s", flush=True)
            write_report(seed, i + 1, a.every, t0, counts, codes, spent, failures, slowest,
                         startup)
    shutil.rmtree(base, ignore_errors=True)
    print(f"{len(failures)} failures")


def write_report(seed, trials, every, t0, counts, codes, spent, failures, slowest,
                 startup) -> None:
    report = {
        "machine": machine(), "seed": seed, "trials": trials,
        "subprocess_every": every, "seconds": round(time.monotonic() - t0, 1),
        "kinds": dict(counts), "exit_codes": dict(codes),
        "seconds_by_kind": {k: round(v, 1) for k, v in spent.items()},
        "failures": failures, "slowest_seconds": round(slowest[0], 2),
        "slowest": slowest[1], "subprocess_startup_seconds": round(startup, 2),
    }
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / "fuzz.json").write_text(json.dumps(report, indent=2) + "\n")


if __name__ == "__main__":
    main()
