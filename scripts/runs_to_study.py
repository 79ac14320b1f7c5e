#!/usr/bin/env python3
"""Assemble single `hbsfrac run` outputs into a study folder that scripts/study_tables.py and
scripts/point_table.py read (pure Python, no packages).

    python3 scripts/runs_to_study.py OUT_DIR [--rows-from STUDY_DIR:COLUMN=VALUE ...]
        [--sigma-t A_MPA,B] RUN_DIR...

Writes OUT_DIR/study.csv with the columns of `hbsfrac study`'s study.csv, one row per RUN_DIR
(from its summary.json), plus the rows of STUDY_DIR/study.csv whose COLUMN equals VALUE (as
written there), sorted by injection rate, stresses, Sh and seed; and OUT_DIR/study.md with the
sigma_t(Sh) line of the first --rows-from study (what study_tables.py reads), or, without
one, the fit sigma_t = A_MPA MPa * exp(B * Sh) given by --sigma-t (the values the runs'
`hbsfrac study` would have used, its --sigma-t-a and --sigma-t-b). Used for a rate study
whose points were run one by one (docs/studies.md).
"""
import csv
import json
import os
import sys

COLUMNS = [
    "hydrate_saturation", "measured_saturation", "sigma_x_pa", "sigma_y_pa",
    "injection_rate_m3s", "seed", "breakdown", "breakdown_pressure_pa", "breakdown_time_s",
    "peak_pressure_pa", "cracks_total", "cracks_tensile", "cracks_shear", "cracks_ss",
    "cracks_sh", "cracks_hh", "fracture_extent_m", "fracture_connected_extent_m",
    "fracture_orientation_deg", "fracture_connected_orientation_deg", "end_reason", "steps",
    "wall_time_s", "cycles_to_peak", "warnings", "consolidated_saturation",
]


def fmt(v):
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    return repr(v) if isinstance(v, float) else str(v)


def row_of_run(d):
    s = json.load(open(os.path.join(d, "summary.json")))
    if s.get("scene") != "hf":
        sys.exit(f"{d}: not an hf run (scene {s.get('scene')!r})")
    hf, c, smp = s["params"]["hf"], s["cracks"], s["sample"]
    requested = s["params"]["sample"]["hydrate_saturation"]
    measured = smp.get("consolidated_saturation", smp["hydrate_saturation"])
    v = {
        "hydrate_saturation": requested, "measured_saturation": measured,
        "sigma_x_pa": hf["sigma_x"], "sigma_y_pa": hf["sigma_y"],
        "injection_rate_m3s": hf["injection_rate"], "seed": s["seed"],
        "breakdown": s["breakdown"], "breakdown_pressure_pa": s["breakdown_pressure_pa"],
        "breakdown_time_s": s["breakdown_time_s"], "peak_pressure_pa": s["peak_pressure_pa"],
        "cracks_total": c["total"], "cracks_tensile": c["tensile"], "cracks_shear": c["shear"],
        "cracks_ss": c["ss"], "cracks_sh": c["sh"], "cracks_hh": c["hh"],
        "fracture_extent_m": s["fracture_extent_m"],
        "fracture_connected_extent_m": s["fracture_connected_extent_m"],
        "fracture_orientation_deg": s["fracture_orientation_deg"],
        "fracture_connected_orientation_deg": s["fracture_connected_orientation_deg"],
        "end_reason": s["end_reason"], "steps": s["steps"], "wall_time_s": s["wall_time_s"],
        "cycles_to_peak": s["cycles_to_peak"], "warnings": len(s["warnings"]),
        "consolidated_saturation": smp.get("consolidated_saturation"),
    }
    return {k: fmt(v[k]) for k in COLUMNS}


def main(argv):
    if len(argv) < 2:
        sys.exit(__doc__)
    out, rest = argv[0], argv[1:]
    rows, runs = [], []
    given, from_study = None, None  # the sigma_t(Sh) line: from --sigma-t, from a study
    i = 0
    while i < len(rest):
        if rest[i] == "--sigma-t":
            a, _, b = rest[i + 1].partition(",")
            given = f"sigma_t(Sh) = {float(a):.4f} MPa * exp({float(b):.4f} * Sh)"
            i += 2
        elif rest[i] == "--rows-from":
            spec = rest[i + 1]
            study, _, cond = spec.partition(":")
            col, _, val = cond.partition("=")
            if not col:
                sys.exit(f"--rows-from {spec}: expected STUDY_DIR:COLUMN=VALUE")
            with open(os.path.join(study, "study.csv")) as f:
                got = [r for r in csv.DictReader(f) if r.get(col) == val]
            if not got:
                sys.exit(f"--rows-from {spec}: no row of {study}/study.csv has {col} = {val}")
            rows += [{k: r.get(k, "") for k in COLUMNS} for r in got]
            if from_study is None:
                with open(os.path.join(study, "study.md")) as f:
                    from_study = next((ln.strip() for ln in f if ln.startswith("sigma_t(Sh) =")), None)
            i += 2
        else:
            runs.append(rest[i])
            i += 1
    sigma_line = given or from_study
    if sigma_line is None:
        sys.exit("no sigma_t(Sh) fit: give --rows-from a study, or --sigma-t A_MPA,B")
    rows += [row_of_run(d) for d in runs]
    rows.sort(key=lambda r: (float(r["injection_rate_m3s"]), float(r["sigma_x_pa"]),
                             float(r["sigma_y_pa"]), float(r["hydrate_saturation"]),
                             int(r["seed"])))
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(out, "study.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS)
        w.writeheader()
        w.writerows(rows)
    with open(os.path.join(out, "study.md"), "w") as f:
        f.write(f"Assembled by scripts/runs_to_study.py from {len(runs)} runs and "
                f"{len(rows) - len(runs)} study rows.\n\n{sigma_line}\n")
    print(f"wrote {out}/study.csv ({len(rows)} rows) and {out}/study.md")


if __name__ == "__main__":
    main(sys.argv[1:])
