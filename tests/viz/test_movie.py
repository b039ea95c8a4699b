"""``phasefield-vesicle movie``: gif and mp4 of small runs (one phase, two phases, 3D)."""

from __future__ import annotations

import contextlib
import hashlib
import io
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest
from PIL import Image

from phasefield_vesicle import cli
from phasefield_vesicle.errors import ResultError, UsageError
from phasefield_vesicle.run import run
from phasefield_vesicle.viz.movie import make_movie

ROOT = Path(__file__).resolve().parents[2]


def _axisymmetric(scene_factory, **sections):
    return scene_factory(cells=(25, 64), eps=0.12, initial="prolate", v=0.9,
                         grid={"box": [1.5, 3.84]},
                         dynamics={"dt_max": 0.05, "max_steps": 8},
                         output={"every": 2, "progress": False}, **sections)


@pytest.fixture(scope="module")
def one_phase(scene_factory, tmp_path_factory):
    out = tmp_path_factory.mktemp("one") / "run"
    run(_axisymmetric(scene_factory), out)
    return out


@pytest.fixture(scope="module")
def two_phase(scene_factory, tmp_path_factory):
    out = tmp_path_factory.mktemp("two") / "run"
    run(_axisymmetric(scene_factory, phases={"fraction": 0.2, "line_tension": 2.0,
                                             "interface_width": 0.15}), out)
    return out


def _digest(directory: Path) -> dict:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in directory.iterdir()
            if p.suffix in (".h5", ".json")}


def _gif_frames(path: Path) -> list[np.ndarray]:
    with Image.open(path) as im:
        frames = []
        for i in range(im.n_frames):
            im.seek(i)
            frames.append(np.asarray(im.convert("RGB"), dtype=float))
    return frames


def test_one_phase_gif(one_phase, tmp_path):
    before = _digest(one_phase)
    out = make_movie(one_phase, tmp_path / "m.gif", max_frames=3, dpi=50)
    frames = _gif_frames(out)
    assert len(frames) == 3  # 5 snapshots (steps 0, 2, 4, 6, 8) thinned to 3
    assert frames[0].shape == (210, 500, 3)
    assert np.abs(frames[0] - frames[-1]).mean() > 0.1  # the shape and marker moved
    assert _digest(one_phase) == before, "the movie changed the result"
    assert not list(tmp_path.glob(".*tmp*"))


def test_two_phase_mp4(two_phase, tmp_path):
    imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg")
    out = make_movie(two_phase, tmp_path / "m.mp4", max_frames=4, dpi=50, fps=4)
    frames, seconds = imageio_ffmpeg.count_frames_and_secs(str(out))
    assert frames == 4 and seconds == pytest.approx(1.0, abs=0.3)


def test_two_phase_is_coloured_by_composition(two_phase, tmp_path):
    """Phase A (u = +1, the top cap) red, phase B blue."""
    out = make_movie(two_phase, tmp_path / "m.gif", max_frames=1, dpi=60)
    frame = _gif_frames(out)[0]
    red = (frame[..., 0] > 150) & (frame[..., 2] < 100)
    blue = (frame[..., 2] > 150) & (frame[..., 0] < 100)
    assert red.sum() > 50 and blue.sum() > red.sum()  # B covers 80 % of the area


def test_3d_gif(scene_factory, tmp_path):
    scene = scene_factory("3d", (32, 32, 32), eps=0.21, grid={"box": [3.3] * 3},
                          phases={"fraction": 0.3, "interface_width": 0.21},
                          dynamics={"max_steps": 2, "dt_max": 0.05},
                          output={"every": 1, "progress": False})
    run(scene, tmp_path / "run")
    out = make_movie(tmp_path / "run", tmp_path / "m3d.gif", max_frames=2, dpi=40)
    assert len(_gif_frames(out)) == 2


def test_cli_default_output_and_one_line_errors(one_phase, tmp_path):
    env = {"PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg", "PATH": "/usr/bin:/bin"}
    proc = subprocess.run([sys.executable, "-m", "phasefield_vesicle", "movie", str(one_phase),
                           "--frames", "2", "--dpi", "40"], capture_output=True, text=True,
                          env=env, timeout=300)
    assert proc.returncode == 0, proc.stderr
    path = Path(proc.stdout.strip())
    assert path.parent == one_phase and path.name in ("movie.mp4", "movie.gif")
    assert path.stat().st_size > 1000

    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = cli.main(["movie", str(one_phase), "--out", str(tmp_path / "m.avi")])
    assert code == 2 and "unknown movie format" in err.getvalue()
    assert len(err.getvalue().strip().splitlines()) == 1


def test_mp4_without_ffmpeg_says_how_to_get_it(one_phase, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)
    with pytest.raises(UsageError, match=r"phasefield-vesicle\[movie\]"):
        make_movie(one_phase, tmp_path / "m.mp4")
    from phasefield_vesicle.viz.movie import default_movie_path

    assert default_movie_path(one_phase).suffix == ".gif"


def test_results_without_snapshots_or_of_the_sharp_model(one_phase, tmp_path):
    import shutil

    d = tmp_path / "copy"
    shutil.copytree(one_phase, d)
    with h5py.File(d / "result.h5", "a") as f:  # an index that lists no snapshots
        for name in ("phi", "t", "step"):
            del f[name]
        f.create_dataset("t", data=np.zeros(0))
        f.create_dataset("step", data=np.zeros(0, dtype=int))
    with pytest.raises(ResultError, match="no snapshots"):
        make_movie(d, tmp_path / "m.gif")
    with h5py.File(d / "result.h5", "a") as f:
        f.attrs["model"] = "sharp"
    with pytest.raises(ResultError, match="sharp"):
        make_movie(d, tmp_path / "m.gif")
    assert not (tmp_path / "m.gif").exists()


def test_an_existing_movie_is_replaced_whole(one_phase, tmp_path):
    target = tmp_path / "m.gif"
    target.write_bytes(b"old")
    make_movie(one_phase, target, max_frames=1, dpi=30)
    assert target.read_bytes()[:6] in (b"GIF89a", b"GIF87a")
    assert [p.name for p in tmp_path.iterdir()] == ["m.gif"]


def test_movie_of_a_scene_file_runs_it_first(tmp_path, capsys):
    config = tmp_path / "scene.toml"
    config.write_text("""
[scene]
name = "m"
[membrane]
initial = "prolate"
reduced_volume = 0.9
[grid]
cells = [25, 64]
box = [1.5, 3.84]
interface_width = 0.12
[dynamics]
max_steps = 2
[output]
every = 1
""")
    code = cli.main(["movie", str(config), "--run-dir", str(tmp_path / "run"), "--out",
                     str(tmp_path / "m.gif"), "--frames", "3", "--dpi", "30", "--quiet",
                     "--set", "dynamics.max_steps=3"])
    assert code == 0, capsys.readouterr().err
    assert len(_gif_frames(tmp_path / "m.gif")) == 3  # steps 0..3 thinned to 3
    assert (tmp_path / "run" / "summary.json").exists()
    capsys.readouterr()
    assert cli.main(["movie", str(tmp_path / "run"), "--out", str(tmp_path / "n.gif"),
                     "--frames", "3", "--dpi", "30"]) == 0
    err = capsys.readouterr().err  # not silent: frame counts with the time left
    assert "movie: frame 3 / 3" in err and "s left" in err
    assert cli.main(["movie", str(tmp_path / "run"), "--set", "a.b=1"]) == 2


def test_movie_of_a_sharp_scene_is_refused_before_running(tmp_path, capsys):
    config = tmp_path / "sharp.toml"
    config.write_text('[scene]\nname = "s"\nmodel = "sharp"\n')
    assert cli.main(["movie", str(config), "--run-dir", str(tmp_path / "run")]) == 2
    assert "sharp-model scene" in capsys.readouterr().err
    assert not (tmp_path / "run").exists()
