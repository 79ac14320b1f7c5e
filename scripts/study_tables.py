#!/usr/bin/env python3
"""Per-point tables and the fits of docs/studies.md from the study.csv files of
`hbsfrac study` (pure Python, no packages).

    python3 scripts/study_tables.py DIR_SATURATION DIR_STRESS [DIR_RATE]

Each DIR holds a study.csv (the rate study may be left out). Prints markdown: one table per study (the mean and sample standard
deviation over the seeds of each point, over the runs that broke down for Pb), the fit
Pb = a*exp(b*Sh) over the saturation study's runs, and the Kirsch-form least-squares fit
Pb = A*sigma_t + B*sigma_1 + C*sigma_2 over the runs of all the studies that broke down,
with sigma_t(Sh) = a*exp(b*Sh) the model's Brazilian fit that the studies themselves used
(the line "sigma_t(Sh) = ..." of each study.md, which `hbsfrac study` writes from its
--sigma-t-a and --sigma-t-b; the studies given must agree on it). Sh is the saturation each
run measured where its request is met (study.csv's measured_saturation; the request where an
older study.csv lacks it), in the fits and in the tables' Kirsch column alike.
"""
import csv
import math
import re
import sys

SIGMA_T = None  # (a in Pa, b), read from the studies' study.md


def sigma_t(sh):
    return SIGMA_T[0] * math.exp(SIGMA_T[1] * sh)


def read_sigma_t(d):
    """The sigma_t(Sh) fit a study used, from its study.md."""
    with open(f"{d}/study.md") as f:
        text = f.read()
    m = re.search(r"sigma_t\(Sh\) = ([0-9.eE+-]+) MPa \* exp\(([0-9.eE+-]+) \* Sh\)", text)
    if not m:
        sys.exit(f"{d}/study.md: no line 'sigma_t(Sh) = A MPa * exp(B * Sh)'")
    return float(m.group(1)) * 1e6, float(m.group(2))


def measured_sh(r):
    m = r.get("measured_saturation")
    return m if m is not None else r["hydrate_saturation"]


def mean_sd(v):
    if not v:
        return None, None
    m = sum(v) / len(v)
    sd = math.sqrt(sum((x - m) ** 2 for x in v) / (len(v) - 1)) if len(v) > 1 else 0.0
    return m, sd


def axial_mean_deg(v):
    """Mean of axes (degrees in [0, 180)): the angle of the mean of the doubled-angle vectors."""
    if not v:
        return None
    c = sum(math.cos(math.radians(2 * a)) for a in v)
    s = sum(math.sin(math.radians(2 * a)) for a in v)
    return (math.degrees(math.atan2(s, c)) / 2) % 180


def read(d):
    with open(f"{d}/study.csv") as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        for k, v in r.items():
            if k in ("breakdown",):
                r[k] = v == "true"
            elif k != "end_reason":
                r[k] = float(v) if v not in ("", "None", "NaN") else None
    return rows


def fmt(m, sd, scale=1.0, digits=2):
    if m is None:
        return "-"
    return f"{m / scale:.{digits}f} ± {sd / scale:.{digits}f}"


def table(name, rows):
    keys = []
    for r in rows:
        k = (r["hydrate_saturation"], r["sigma_x_pa"], r["sigma_y_pa"], r["injection_rate_m3s"])
        if k not in keys:
            keys.append(k)
    out = [f"### {name}", ""]
    out.append(
        "| Sh | sigma_x (MPa) | sigma_y (MPa) | Q (m^3/s) | runs (broke down) | Pb (MPa) | "
        "Kirsch (MPa) | t_b (ms) | cracks | tensile % | s_s | s_h | h_h | extent (mm) | trend (deg from x) | "
        "trend from the hole (deg from x) |"
    )
    out.append("|" + "---|" * 16)
    for k in keys:
        g = [r for r in rows if (r["hydrate_saturation"], r["sigma_x_pa"], r["sigma_y_pa"],
                                 r["injection_rate_m3s"]) == k]
        b = [r for r in g if r["breakdown"]]
        pb = mean_sd([r["breakdown_pressure_pa"] for r in b])
        tb = mean_sd([r["breakdown_time_s"] for r in b])
        cr = mean_sd([r["cracks_total"] for r in g])
        tot = sum(r["cracks_total"] for r in g)
        ten = sum(r["cracks_tensile"] for r in g)
        sh, sx, sy, q = k
        s1, s2 = max(sx, sy), min(sx, sy)
        kir = sigma_t(mean_sd([measured_sh(r) for r in g])[0]) - s1 + 3 * s2
        trend = axial_mean_deg([r["fracture_orientation_deg"] for r in g
                                if r["fracture_orientation_deg"] is not None])
        # the fracture grown from the hole (study.csv of 2026-12-18 on; "-" before)
        trend_hole = axial_mean_deg([r.get("fracture_connected_orientation_deg") for r in g
                                     if r.get("fracture_connected_orientation_deg") is not None])
        out.append(
            f"| {sh:g} | {sx / 1e6:g} | {sy / 1e6:g} | {q:g} | {len(g)} ({len(b)}) | "
            f"{fmt(*pb, 1e6)} | {kir / 1e6:.2f} | {fmt(*tb, 1e-3)} | {fmt(*cr, 1, 1)} | "
            f"{100 * ten / tot if tot else 0:.0f} | "
            + " | ".join(f"{mean_sd([r[c] for r in g])[0]:.1f}"
                         for c in ("cracks_ss", "cracks_sh", "cracks_hh"))
            + f" | {fmt(*mean_sd([r['fracture_extent_m'] for r in g]), 1e-3)} | "
            + (f"{trend:.0f}" if trend is not None else "-")
            + " | "
            + (f"{trend_hole:.0f}" if trend_hole is not None else "-")
            + " |"
        )
    return out


def solve3(a, b):
    # Gaussian elimination with partial pivoting on a 3x3 system
    m = [row[:] + [bb] for row, bb in zip(a, b)]
    for c in range(3):
        p = max(range(c, 3), key=lambda r: abs(m[r][c]))
        m[c], m[p] = m[p], m[c]
        if abs(m[c][c]) < 1e-300:
            return None
        for r in range(3):
            if r != c:
                f = m[r][c] / m[c][c]
                m[r] = [x - f * y for x, y in zip(m[r], m[c])]
    return [m[i][3] / m[i][i] for i in range(3)]


def main(dirs):
    global SIGMA_T
    fits = [read_sigma_t(d) for d in dirs]
    if any(f != fits[0] for f in fits):
        sys.exit(f"the studies used different sigma_t(Sh) fits: {fits}")
    SIGMA_T = fits[0]
    names = ["Saturation", "In-situ stress", "Injection rate"]
    studies = [read(d) for d in dirs]
    out = []
    for n, rows in zip(names, studies):
        out += table(n, rows) + [""]
    sat = [r for r in studies[0] if r["breakdown"]]
    # log-linear least squares for Pb = a*exp(b*Sh)
    xs = [measured_sh(r) for r in sat]
    ys = [math.log(r["breakdown_pressure_pa"]) for r in sat]
    n = len(xs)
    mx, my = sum(xs) / n, sum(ys) / n
    b = sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sum((x - mx) ** 2 for x in xs)
    a = math.exp(my - b * mx)
    out.append(f"Saturation fit over its {n} runs that broke down: "
               f"Pb = {a / 1e6:.3f} MPa * exp({b:.3f} * Sh).")
    allb = [r for rows in studies for r in rows if r["breakdown"]]
    X = [[sigma_t(measured_sh(r)), max(r["sigma_x_pa"], r["sigma_y_pa"]),
          min(r["sigma_x_pa"], r["sigma_y_pa"])] for r in allb]
    Y = [r["breakdown_pressure_pa"] for r in allb]
    ata = [[sum(x[i] * x[j] for x in X) for j in range(3)] for i in range(3)]
    aty = [sum(x[i] * y for x, y in zip(X, Y)) for i in range(3)]
    c = solve3(ata, aty)
    if c:
        res = [y - sum(ci * xi for ci, xi in zip(c, x)) for x, y in zip(X, Y)]
        rms = math.sqrt(sum(e * e for e in res) / len(res))
        out.append(
            f"Kirsch-form fit over the {len(allb)} runs of the {len(dirs)} studies that broke down: "
            f"Pb = {c[0]:.2f}*sigma_t {c[1]:+.2f}*sigma_1 {c[2]:+.2f}*sigma_2 "
            f"(rms residual {rms / 1e6:.2f} MPa); the classical form is 1, -1, +3."
        )
    print("\n".join(out))


if __name__ == "__main__":
    if len(sys.argv) not in (3, 4):
        sys.exit(__doc__)
    main(sys.argv[1:])
