"""``python -m phasefield_vesicle``: the command line. A SIGINT or SIGTERM while it
starts (the imports take a second or two) ends it with one line and exit 130 / 143;
the command sets its own handlers (signals.py); after it both are ignored, so that the
exit of a finished command is not cut short.

An interrupted command ends with ``os._exit`` (after the atexit functions and a flush):
CPython marks a KeyboardInterrupt that passes through ``exec`` or ``eval`` of a string
(dataclasses and namedtuple do that while a module is imported) as unhandled, even
when it is caught, and then ends a ``-m`` process by SIGINT instead of with its exit
code (tests/test_signals.py)."""

import signal
import sys


def _starting(signum, frame):
    name = signal.Signals(signum).name
    print(f"phasefield-vesicle: {name} while starting; nothing was run", file=sys.stderr)
    raise SystemExit(128 + signum)


for _s in (signal.SIGINT, signal.SIGTERM):
    signal.signal(_s, _starting)

from .cli import main  # noqa: E402

for _s in (signal.SIGINT, signal.SIGTERM):
    signal.signal(_s, signal.SIG_IGN)
_code = main()
if _code == 128 + signal.SIGINT:
    import atexit
    import os

    atexit._run_exitfuncs()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(_code)
sys.exit(_code)
