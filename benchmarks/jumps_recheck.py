"""Recheck stored phase-field runs (those of benchmarks/jumps_convergence.py, or any
others) with the current ``check``: per run the verdict and each row's residual /
tolerance and status, then per condition the calibration statistic of
analysis/jumps.py's WIDTH_COEFFICIENTS, (|residual| - 3 error) / (w kappa) over the
decided rows, kappa = max(1, |kappa_nu|, |kappa_tau|) at the boundary, and the
coefficient it gives: 1.5 times its largest value, rounded up to a multiple of 0.25, at
least 0.25 (docs/theory.md, "Certifying an equilibrium").

    PYTHONPATH=. python benchmarks/jumps_recheck.py RUN_DIR [RUN_DIR ...]
"""

import math
import sys

from phasefield_vesicle.analysis.jumps import WIDTH_COEFFICIENTS
from phasefield_vesicle.check import check_result

rows = {}
for d in sys.argv[1:]:
    rep = check_result(d)
    st = rep.settings
    w = max(st["eps"], st["xi"])
    b = rep.boundaries[0]
    kappa = b.conditions[0].inputs["curvature"]
    line = []
    for c in b.conditions:
        stat = (abs(c.residual) - 3 * c.error) / (w * kappa)
        if c.status != "unresolvable":
            rows.setdefault(c.name, []).append((stat, d))
        line.append(f"{c.name[:6]} {c.residual:+.2e}/{c.tolerance:.2e}{c.status[0]}")
    print(d, rep.verdict, f"w = {w:.4g}, kappa = {kappa:.3g}", "; ".join(line))
print()
print("condition  max (|r| - 3 err)/(w kappa) over decided rows   coefficient   shipped")
for k, v in rows.items():
    m, where = max(v)
    c = max(0.25, math.ceil(1.5 * m / 0.25 - 1e-9) * 0.25)
    print(f"{k:10s} {m:+.3f} ({where})  {c:.2f}  {WIDTH_COEFFICIENTS[k]}")
