"""Damaged HDF5 metadata is refused, never a hang or a crash (issue 17, the fuzz
benchmark's raw-byte damage): result files are written in the 1.10 file format, whose
superblock, object headers and chunk indexes carry checksums.

Every block of ``result.h5`` is zeroed in turn and the copy opened and summarised
(``info``) in one child process with a time limit: a loop inside libhdf5 cannot be
ended from Python, so only a child process shows it.
"""

from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

from phasefield_vesicle.run import run

#: zeroed block and stride (bytes): blocks overlap, so every byte is in one
BLOCK, STRIDE = 160, 128

CHILD = textwrap.dedent("""
    import contextlib, io, shutil, sys
    from pathlib import Path
    from phasefield_vesicle import cli
    source, work = Path(sys.argv[1]), Path(sys.argv[2])
    data = (source / "result.h5").read_bytes()
    codes = {}
    for start in range(0, len(data), %(stride)d):
        shutil.copytree(source, work, dirs_exist_ok=True)
        damaged = bytearray(data)
        damaged[start:start + %(block)d] = bytes(len(damaged[start:start + %(block)d]))
        (work / "result.h5").write_bytes(bytes(damaged))
        err = io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            code = cli.main(["info", str(work)])
        if code not in (0, 2) or "internal error" in err.getvalue():
            print(f"offset {start}: exit {code}: {err.getvalue()!r}")
        codes[code] = codes.get(code, 0) + 1
    print("codes", codes)
""") % {"stride": STRIDE, "block": BLOCK}


@pytest.fixture(scope="module")
def finished(scene_factory, tmp_path_factory):
    out = tmp_path_factory.mktemp("meta") / "run"
    run(scene_factory(cells=(25, 64), eps=0.12, initial="prolate", v=0.9,
                      grid={"box": [1.5, 3.84]},
                      dynamics={"max_steps": 2}, output={"every": 1, "progress": False}),
        out)
    return out


def test_result_files_are_written_in_the_checksummed_format(finished):
    """Superblock version 3 (byte 8 after the signature) is the 1.10 format's."""
    for name in ("result.h5", "grid.h5", "snapshots/000000001.h5"):
        head = (finished / name).read_bytes()[:9]
        assert head[:8] == b"\x89HDF\r\n\x1a\n" and head[8] >= 3, (name, head)


def test_every_zeroed_block_of_the_index_is_refused_in_time(finished, tmp_path):
    p = subprocess.run([sys.executable, "-c", CHILD, str(finished), str(tmp_path / "w")],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr[-2000:]
    lines = p.stdout.splitlines()
    assert lines[-1].startswith("codes"), p.stdout[-2000:]
    assert lines[:-1] == [], "\n".join(lines[:20])
    assert "2" in lines[-1]  # damage was found, not only passed over
