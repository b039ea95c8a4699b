"""Resume validates the checkpoint (issue 17, item 6): every loop number's type and
range, the multipliers and events, and the checkpoint's agreement with the stored
series; a bad one stops ``run --resume`` with one line and exit 2, touching nothing."""

from __future__ import annotations

import contextlib
import hashlib
import io
import shutil

import h5py
import numpy as np
import pytest
from small_scenes import tiny_toml

from phasefield_vesicle import cli
from phasefield_vesicle.config import scene_from_text
from phasefield_vesicle.run import run

DAMAGE = {
    # case: (checkpoint attribute, value written, words of the message)
    "dt_next = 0 (a frozen state)": ("dt_next", 0.0, "dt_next = 0.0"),
    "dt_next negative": ("dt_next", -1e-3, "dt_next"),
    "dt_next inf": ("dt_next", np.inf, "dt_next"),
    "dt negative": ("dt", -1.0, "dt = -1.0"),
    "step 10^6 (not in the series)": ("step", 10**6, "the series ends at step 3"),
    "negative step": ("step", -1, "step = -1"),
    "fractional step": ("step", 2.5, "expected a finite integer"),
    "step of another row": ("step", 1, "the series has t"),
    "negative t": ("t", -0.5, "t = -0.5"),
    "t not the series' t": ("t", 123.0, "the series has t"),
    "rejected fractional": ("rejected", 0.5, "rejected"),
    "steady negative": ("steady", -2, "steady"),
    "multipliers NaN": ("multipliers", [np.nan, 1.0, 0.0], "multipliers"),
    "multipliers of the wrong count": ("multipliers", [1.0, 2.0], "expected 3"),
    "multipliers text": ("multipliers", "lots", "multipliers"),
    "stage multipliers inf": ("stage_multipliers", [np.inf], "stage_multipliers"),
    "events not JSON": ("events", "[{", "events"),
    "events not a list": ("events", '{"event": "pinch-off"}', "events"),
    "events of numbers": ("events", "[1, 2]", "events"),
    "event without a name": ("events", '[{"step": 3}]', "events"),
    "events nested 10^5 deep": ("events", "[" * 100_000 + "]" * 100_000, "events"),
}


@pytest.fixture(scope="module")
def interrupted(tmp_path_factory):
    """A 3-step run whose summary is removed: resumable, as if killed at the end."""
    out = tmp_path_factory.mktemp("checkpoint") / "run"
    run(scene_from_text(tiny_toml("checkpoint", 3, tolerance=None), "<checkpoint>"), out)
    (out / "summary.json").unlink()
    return out


def _main(*args) -> tuple[int, list[str]]:
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = cli.main([str(a) for a in args])
    return code, err.getvalue().splitlines()


def _digest(d):
    return {str(p.relative_to(d)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(d.rglob("*")) if p.is_file()}


def test_the_undamaged_checkpoint_resumes(interrupted, tmp_path):
    d = tmp_path / "ok"
    shutil.copytree(interrupted, d)
    code, lines = _main("run", "--resume", d, "--quiet")
    assert code == 0, lines


@pytest.mark.parametrize("case", list(DAMAGE))
def test_a_damaged_checkpoint_is_one_line_exit_2(interrupted, tmp_path, case):
    key, value, words = DAMAGE[case]
    d = tmp_path / "damaged"
    shutil.copytree(interrupted, d)
    with h5py.File(d / "result.h5", "a") as f:
        f["checkpoint"].attrs[key] = value
    before = _digest(d)
    code, lines = _main("run", "--resume", d, "--quiet")
    errors = [ln for ln in lines if "error" in ln]
    assert code == 2 and len(errors) == 1, lines
    assert "checkpoint" in errors[0] and words in errors[0], errors[0]
    assert _digest(d) == before
