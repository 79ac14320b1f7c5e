#!/usr/bin/env python3
"""One markdown row per point of a study, over its seeds, from the study.csv of
`hbsfrac study` (pure Python, no packages): the tables of docs/studies.md.

    python3 scripts/point_table.py DIR sh|sx|rate [--trends] [--factors F1,F2,...]

DIR holds a study.csv; the second argument names the column that tells the points apart
(hydrate saturation, sigma_x or the injection rate). `--trends` adds each seed's fracture
trend (degrees from x) after the extent; `--factors` a column F after the point, with the
step factors the study was run with (its --step-factors, one per point in order).
Columns: the point; the runs that
broke down; the mean and sample standard deviation of Pb over them (MPa); each seed's Pb,
or its peak pressure in brackets where it did not break down; the mean breakdown time (s);
the mean crack count; the tensile share and the s_s / s_h / h_h counts over all the seeds;
the mean fracture extent (mm); the mean cycles and wall time per run.
"""
import csv
import math
import sys

KEYS = {"sh": "hydrate_saturation", "sx": "sigma_x_pa", "rate": "injection_rate_m3s"}


def mean(v):
    return sum(v) / len(v) if v else math.nan


def sd(v):
    if len(v) < 2:
        return math.nan
    m = mean(v)
    return math.sqrt(sum((x - m) ** 2 for x in v) / (len(v) - 1))


def point_label(by, x):
    if by == "sx":
        return f"{x / 1e6:g}"
    if by == "rate":
        return f"{x:.0e}"
    return f"{x:g}"


def rows_of(path):
    with open(path) as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        r["breakdown"] = r["breakdown"] == "true"
    return rows


def table(rows, by, trends=False, factors=None):
    key = KEYS[by]
    points = []
    for r in rows:
        x = float(r[key])
        if x not in points:
            points.append(x)
    head = {"sh": "Sh", "sx": "sigma_x (MPa)", "rate": "Q (m^3/s)"}[by]
    if factors is not None and len(factors) != len(points):
        sys.exit(f"--factors: {len(factors)} values for {len(points)} points")
    cols = [head] + (["F"] if factors else []) + [
        "broke down", "Pb mean (MPa)", "sd",
        "Pb per seed (MPa; peak in brackets where no breakdown)", "t_b mean (s)", "cracks mean",
        "tensile", "s_s / s_h / h_h (all seeds)", "extent mean (mm)"] + (
        ["trend per seed (deg from x)"] if trends else []) + ["cycles mean", "wall mean (s)"]
    out = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for n, x in enumerate(points):
        g = sorted((r for r in rows if float(r[key]) == x), key=lambda r: int(r["seed"]))
        b = [r for r in g if r["breakdown"]]
        pb = [float(r["breakdown_pressure_pa"]) / 1e6 for r in b]
        per_seed = ", ".join(
            f"{float(r['breakdown_pressure_pa']) / 1e6:.2f}" if r["breakdown"]
            else f"({float(r['peak_pressure_pa']) / 1e6:.2f})"
            for r in g
        )
        total = sum(int(r["cracks_total"]) for r in g)
        tensile = sum(int(r["cracks_tensile"]) for r in g)
        kinds = " / ".join(str(sum(int(r[c]) for r in g)) for c in ("cracks_ss", "cracks_sh", "cracks_hh"))
        cells = [point_label(by, x)] + ([f"{factors[n]:g}"] if factors else []) + [
            f"{len(b)}/{len(g)}", f"{mean(pb):.2f}", f"{sd(pb):.2f}", per_seed,
            f"{mean([float(r['breakdown_time_s']) for r in b]):.3f}",
            f"{mean([int(r['cracks_total']) for r in g]):.1f}",
            f"{100 * tensile / total if total else 0:.0f} %", kinds,
            f"{mean([float(r['fracture_extent_m']) * 1e3 for r in g]):.2f}"]
        if trends:
            cells.append(", ".join(
                f"{float(r['fracture_orientation_deg']):.0f}" if r["fracture_orientation_deg"] not in ("", "None")
                else "-" for r in g))
        cells += [f"{mean([int(r['steps']) for r in g]):,.0f}",
                  f"{mean([float(r['wall_time_s']) for r in g]):.0f}"]
        out.append("| " + " | ".join(cells) + " |")
    return out


def main(argv):
    args = argv[1:]
    trends = "--trends" in args
    args = [a for a in args if a != "--trends"]
    factors = None
    if "--factors" in args:
        k = args.index("--factors")
        if k + 1 >= len(args):
            sys.exit(__doc__)
        factors = [float(v) for v in args[k + 1].split(",")]
        del args[k:k + 2]
    if len(args) != 2 or args[1] not in KEYS:
        sys.exit(__doc__)
    print("\n".join(table(rows_of(f"{args[0]}/study.csv"), args[1], trends, factors)))


if __name__ == "__main__":
    main(sys.argv)
