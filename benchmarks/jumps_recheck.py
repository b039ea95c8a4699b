"""Recheck stored phase-field runs (those of benchmarks/jumps_convergence.py, or any
others) with the current ``check``: per run the verdict and each row's residual /
tolerance and status, then per condition the calibration statistic of
analysis/jumps.py's WIDTH_COEFFICIENTS, (|residual| - 3 error) / w over the decided rows
(docs/theory.md, "Certifying an equilibrium").

    PYTHONPATH=. python benchmarks/jumps_recheck.py RUN_DIR [RUN_DIR ...]
"""

import sys

from phasefield_vesicle.analysis.jumps import WIDTH_COEFFICIENTS
from phasefield_vesicle.check import check_result

rows = {}
for d in sys.argv[1:]:
    rep = check_result(d)
    st = rep.settings
    w = max(st["eps"], st["xi"])
    b = rep.boundaries[0]
    line = []
    for c in b.conditions:
        stat = (abs(c.residual) - 3 * c.error) / w
        if c.status != "unresolvable":
            rows.setdefault(c.name, []).append((stat, d))
        line.append(f"{c.name[:6]} {c.residual:+.2e}/{c.tolerance:.2e}{c.status[0]}")
    print(d, rep.verdict, f"w = {w:.4g}", "; ".join(line))
print()
print("condition  max (|r| - 3 err)/w over decided rows   1.5 x that   shipped c")
for k, v in rows.items():
    m, where = max(v)
    print(f"{k:10s} {m:+.3f} ({where})  {1.5 * m:.3f}  {WIDTH_COEFFICIENTS[k]}")
