"""Pressure curves of `hf` runs, shared by the bench scripts that compare runs
(bench/paper_regime_kf.sh, bench/paper_regime_step.sh): a run's injection pressure against
time from its timeseries.csv, linear interpolation on it, and the relative L2 distance the
accuracy benchmark uses (src/bench/accuracy.rs)."""
import bisect
import csv
import functools
import pathlib


@functools.lru_cache(maxsize=None)
def curve(d):
    """(times, pressures) of the run in folder `d`."""
    t, p = [], []
    with open(pathlib.Path(d) / "timeseries.csv") as f:
        for r in csv.DictReader(f):
            t.append(float(r["time_s"]))
            p.append(float(r["injection_pressure_pa"]))
    return t, p


def at(c, x):
    """The curve `c` at time `x`, linear between its points, held at its ends."""
    t, p = c
    i = bisect.bisect_left(t, x)
    if i <= 0:
        return p[0]
    if i >= len(t):
        return p[-1]
    w = (x - t[i - 1]) / (t[i] - t[i - 1])
    return p[i - 1] + w * (p[i] - p[i - 1])


def rel_l2(a, b):
    """|a - b| / |b| over equal-length samples."""
    return (sum((x - y) ** 2 for x, y in zip(a, b)) / sum(y * y for y in b)) ** 0.5
