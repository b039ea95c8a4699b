"""The explicit (py-pde) stepper leaks none of py-pde's log messages to the command line
(issue 16, item 7): its controller warns "Spent more time on handling trackers ..."
whenever the run's recording tracker costs more than the explicit steps, which is the
rule, not a fault."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

SCENE = """\
[scene]
name = "explicit-quiet"
[membrane]
initial = "prolate"
reduced_volume = 0.9
[grid]
cells = [28, 72]
interface_width = 0.2
[dynamics]
stepper = "explicit"
max_steps = 20
tolerance = 1e-30
[output]
every = 5
progress = false
"""

# Each record made to cost 0.3 s of CPU: py-pde's profiler then finds more time in the
# tracker than in the solver (and more than its 1 s threshold), and would warn.
SLOW_RECORDS = textwrap.dedent("""\
    import sys, time
    from phasefield_vesicle import cli
    from phasefield_vesicle.run import Recorder

    real = Recorder.record

    def record(self, *args, **kw):
        end = time.process_time() + 0.3
        while time.process_time() < end:
            pass
        return real(self, *args, **kw)

    Recorder.record = record
    sys.exit(cli.main(sys.argv[1:]))
""")


def test_an_explicit_cli_run_prints_no_py_pde_message(tmp_path):
    config = tmp_path / "explicit.toml"
    config.write_text(SCENE)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(ROOT), os.environ.get("PYTHONPATH", "")])}
    proc = subprocess.run([sys.executable, "-c", SLOW_RECORDS, "run", str(config), "--out",
                           str(tmp_path / "out")], capture_output=True, text=True, env=env,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "stop_reason              max_steps" in proc.stdout
    for text in (proc.stdout, proc.stderr):
        for message in ("Spent more time", "handling trackers", "Simulation finished",
                        "Simulation aborted", "pde."):
            assert message not in text, text
    # stderr holds the run's own line only
    assert proc.stderr.strip().splitlines() == [
        f"phasefield-vesicle: running scene 'explicit-quiet' (phase-field, axisymmetric) "
        f"-> {tmp_path / 'out'}"]


def test_quiet_pde_restores_the_logger_level():
    import logging

    from phasefield_vesicle.dynamics.explicit import quiet_pde

    logger = logging.getLogger("pde")
    old = logger.level
    logger.setLevel(logging.INFO)
    try:
        with quiet_pde():
            assert not logger.isEnabledFor(logging.WARNING)
            assert logger.isEnabledFor(logging.ERROR)
        assert logger.level == logging.INFO
    finally:
        logger.setLevel(old)
