"""dynamics.surface_constraints: the phi = 0 surface holds the scene's area, reduced
volume and phase fraction (surface_targets.py), and a resumed run keeps its moved
targets."""

import math

import numpy as np
import pytest

from phasefield_vesicle.io.results import load_result
from phasefield_vesicle.run import resume_run, run
from phasefield_vesicle.surface_targets import TOLERANCE


def _scene(scene_factory, surface: bool, every: int = 50):
    return scene_factory(cells=(45, 120), eps=0.12, initial="prolate", v=0.9,
                         phases={"fraction": 0.2, "line_tension": 1.0,
                                 "interface_width": 0.15},
                         dynamics={"tolerance": 1e-10, "surface_constraints": surface},
                         output={"every": every, "progress": False})  # fmt: skip


def _offsets(summary: dict) -> tuple[float, float, float]:
    return (summary["area"] / (4 * math.pi) - 1.0,
            summary["reduced_volume"] - summary["reduced_volume_target"],
            summary["fraction"] - 0.2)  # fmt: skip


@pytest.fixture(scope="module")
def held(scene_factory, tmp_path_factory):
    out = tmp_path_factory.mktemp("surface")
    return (run(_scene(scene_factory, False), out / "diffuse"),
            run(_scene(scene_factory, True), out / "surface"))


def test_the_surface_holds_the_scene_numbers(held):
    diffuse, surface = held
    # the diffuse targets leave offsets far above the tolerance on this coarse grid ...
    assert max(map(abs, _offsets(diffuse))) > 100 * TOLERANCE
    assert "surface_corrections" not in diffuse
    # ... the corrected ones hold the phi = 0 surface to it
    area, volume, fraction = _offsets(surface)
    assert abs(area) < 2 * TOLERANCE and abs(fraction) < 2 * TOLERANCE
    assert abs(volume) < 5 * TOLERANCE  # v = 3 V / (4 pi R^3) compounds A and V
    passes = surface["surface_corrections"]
    assert len(passes) >= 2 and max(map(abs, passes[0].values())) > 100 * TOLERANCE
    assert max(map(abs, passes[-1].values())) < TOLERANCE
    assert surface["converged"] and surface["stop_reason"] == "steady state"


def test_a_resumed_run_keeps_its_moved_targets(scene_factory, held, tmp_path,
                                              interrupted_run):
    """Interrupted after its first correction, the run resumes with the moved targets
    (from the checkpoint) and ends where the uninterrupted run ends."""
    full = held[1]
    interrupted_run(_scene(scene_factory, True, every=1), tmp_path / "cut",
                    full["steps"] - 3)
    stored = np.asarray(load_result(tmp_path / "cut").checkpoint["surface_targets"])
    assert stored.size and stored[-1] >= 1  # a correction was made before the cut
    resumed = resume_run(tmp_path / "cut", progress=False)
    assert resumed["steps"] == full["steps"]
    assert resumed["energy"] == pytest.approx(full["energy"], rel=1e-12)
    assert resumed["fraction"] == pytest.approx(full["fraction"], abs=1e-12)
