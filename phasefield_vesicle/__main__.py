"""``python -m phasefield_vesicle``: the command line. A SIGINT or SIGTERM while it
starts (the imports take a second or two) ends it with one line and exit 130 / 143;
the command sets its own handlers (signals.py); after it both are ignored, so that the
exit of a finished command is not cut short."""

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
sys.exit(main())
