"""``check DIR --refine``'s figure (``DIR/refine/certificate.png``): each condition's
relative residual against the interface width w = max(eps, xi) on log axes, its distance
bound by the sharp solution (dashed) where the scene has one, and the slope of the
least order that certifies (docs/theory.md, "Certifying an equilibrium")."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

NAMES = {"we_A": "W-E (A)", "we_B": "W-E (B)"}
#: the legend's words for the certificate's notes (certify.summarize)
NOTES = {"at the noise floor": "noise floor", "its own order": "by its bound",
         "the grid's floor": "grid's floor", "not been seen": "bound does not fall",
         "order below": "order below the least"}


def _why(note: str) -> list[str]:
    return [word for key, word in NOTES.items() if key in note]


def plot_certificate(data: dict[str, Any], png: str | Path) -> Path:
    """Draw a certificate (``Certificate.to_dict()``, the content of certificate.json)
    into ``png``; returns its path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    levels = data["levels"]
    path = [i for i, lv in enumerate(levels) if lv["spacing"] == 1.0]
    w = np.array([levels[i]["width"] for i in path])
    rows = [r for r in data["conditions"] if r["condition"] != "boundaries"]
    fig, ax = plt.subplots(figsize=(10.5, 5.0))
    colours = plt.cm.tab10(np.arange(len(rows)) % 10)
    top = 0.0
    for row, colour in zip(rows, colours, strict=True):
        res = np.abs([row["residuals"][i] for i in path])
        decided = np.array([row["statuses"][i] != "unresolvable" for i in path])
        top = max(top, float(res.max()))
        order = "-" if row["order"] is None else f"{row['order']:.2f}"
        label = f"{NAMES.get(row['condition'], row['condition'])}: order {order}"
        if row.get("order_sharp") is not None:
            label += f", bound {row['order_sharp']:.2f}"
        label += f" ({', '.join([row['verdict'], *_why(row.get('note') or '')])})"
        ax.plot(w, res, "-", color=colour, lw=1.2, label=label)
        ax.plot(w[decided], res[decided], "o", color=colour, ms=4)
        ax.plot(w[~decided], res[~decided], "o", mfc="none", color=colour, ms=5)
        if row.get("bounds") is not None:
            bounds = np.array([np.nan if row["bounds"][i] is None else row["bounds"][i]
                               for i in path])  # fmt: skip
            ax.plot(w, bounds, "--", color=colour, lw=0.8)
    slope = data["min_order"]
    ax.plot(w, top * (w / w[0]) ** slope, ":", color="k", lw=1.5,
            label=f"order {slope:g} (the least that certifies)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.invert_xaxis()
    ax.set_xlabel("interface width w = max(eps, xi)  (R0), refined to the right")
    ax.set_ylabel("|relative residual|   (dashed: its bound by the sharp solution)")
    word = {"pass": "CERTIFIED", "FAIL": "FAIL", "unresolvable": "UNRESOLVABLE"}
    ax.set_title(f"{Path(data['source']).name}: {word[data['verdict']]}  "
                 f"(h ~ w^{data['h_exponent']:g}; open markers: unresolvable)", fontsize=10)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.grid(True, which="both", lw=0.3, alpha=0.5)
    fig.tight_layout()
    png = Path(png)
    png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png, dpi=110)
    plt.close(fig)
    return png
