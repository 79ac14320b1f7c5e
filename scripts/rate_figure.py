#!/usr/bin/env python3
"""Breakdown pressure against injection rate from single `hbsfrac run` outputs (docs/studies.md
made it for the rate study run as single runs, each rate with its own step factor, before
`hbsfrac study rate --step-factors` could; that command's own plot is the study's).

    target/venv/bin/python scripts/rate_figure.py OUT.png RUN_DIR [RUN_DIR ...]

Each RUN_DIR holds a summary.json. Plots, per run, Pb where the run broke down (filled) or its
peak pressure where it did not (hollow), against the injection rate on a log axis, with the
mean Pb of each rate over the runs that broke down; prints one line per rate (needs
matplotlib, which the test venv has).
"""
import json
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    out, dirs = sys.argv[1], sys.argv[2:]
    runs = []
    for d in dirs:
        with open(os.path.join(d, "summary.json")) as f:
            s = json.load(f)
        runs.append((s["params"]["hf"]["injection_rate"], s["seed"], s["breakdown"],
                     s["breakdown_pressure_pa"], s["peak_pressure_pa"]))
    rates = sorted({r[0] for r in runs})
    fig, ax = plt.subplots(figsize=(7, 4.5))
    broke = [(q, pb / 1e6) for q, _, b, pb, _ in runs if b]
    peak = [(q, pk / 1e6) for q, _, b, _, pk in runs if not b]
    if broke:
        ax.scatter(*zip(*broke), color="tab:blue", label="Pb (broke down)", zorder=3)
    if peak:
        ax.scatter(*zip(*peak), facecolors="none", edgecolors="tab:blue",
                   label="peak pressure, no breakdown", zorder=3)
    means = []
    for q in rates:
        pbs = [pb / 1e6 for rq, _, b, pb, _ in runs if rq == q and b]
        n = sum(1 for r in runs if r[0] == q)
        m = sum(pbs) / len(pbs) if pbs else math.nan
        means.append(m)
        print(f"Q {q:g}: {len(pbs)}/{n} broke down, mean Pb {m:.3f} MPa")
    ax.plot(rates, means, color="tab:blue", lw=1, label="mean Pb of the runs that broke down")
    ax.set_xscale("log")
    ax.set_xlabel("injection rate Q (m$^3$/s per metre)")
    ax.set_ylabel("pressure (MPa)")
    ax.set_ylim(bottom=0)
    ax.set_title("Breakdown pressure against injection rate")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="lower right")
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
