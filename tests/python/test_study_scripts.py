"""The docs' table scripts (scripts/runs_to_study.py, scripts/study_tables.py) on small
synthetic studies: single runs assembled into a study folder keep their numbers, the Kirsch
column takes each point's mean measured Sh and the studies' own sigma_t(Sh) fit, and studies
made with different fits are refused."""
import csv
import importlib.util
import json
import math
import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[2]
RUNS_TO_STUDY = ROOT / "scripts" / "runs_to_study.py"
STUDY_TABLES = ROOT / "scripts" / "study_tables.py"
# the study.csv columns, as the assembling script writes them
_spec = importlib.util.spec_from_file_location("runs_to_study", RUNS_TO_STUDY)
_mod = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_mod)
COLUMNS = _mod.COLUMNS


def sigma_line(a_mpa, b):
    return f"sigma_t(Sh) = {a_mpa:.4f} MPa * exp({b:.4f} * Sh), the model's Brazilian calibration\n"


def study(d, rows, a_mpa=0.594, b=1.7):
    d.mkdir(parents=True)
    with open(d / "study.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS)
        w.writeheader()
        for r in rows:
            w.writerow({k: r.get(k, "") for k in COLUMNS})
    (d / "study.md").write_text("A study.\n\n" + sigma_line(a_mpa, b))


def row(sh, measured, sx, sy, q, seed, pb, cracks=10):
    return {
        "hydrate_saturation": sh, "measured_saturation": measured, "sigma_x_pa": sx,
        "sigma_y_pa": sy, "injection_rate_m3s": q, "seed": seed, "breakdown": "true",
        "breakdown_pressure_pa": pb, "breakdown_time_s": 0.1, "peak_pressure_pa": pb,
        "cracks_total": cracks, "cracks_tensile": cracks, "cracks_shear": 0,
        "cracks_ss": cracks, "cracks_sh": 0, "cracks_hh": 0, "fracture_extent_m": 1e-3,
        "fracture_connected_extent_m": 1e-3, "fracture_orientation_deg": 90.0,
        "fracture_connected_orientation_deg": 90.0, "end_reason": "after-breakdown",
        "steps": 1000, "wall_time_s": 1.0, "cycles_to_peak": 900, "warnings": 0,
        "consolidated_saturation": measured,
    }


def run_dir(d, seed, q, pb, broke=True):
    d.mkdir(parents=True)
    s = {
        "scene": "hf", "seed": seed,
        "params": {"sample": {"hydrate_saturation": 0.55},
                   "hf": {"sigma_x": 1e6, "sigma_y": 2.5e6, "injection_rate": q}},
        "sample": {"hydrate_saturation": 0.52, "consolidated_saturation": 0.556},
        "breakdown": broke, "breakdown_pressure_pa": pb if broke else None,
        "breakdown_time_s": 1.0 if broke else None, "peak_pressure_pa": pb,
        "cracks": {"total": 4, "tensile": 4, "shear": 0, "ss": 2, "sh": 1, "hh": 1},
        "fracture_extent_m": 7e-4, "fracture_connected_extent_m": 7e-4,
        "fracture_orientation_deg": 92.5, "fracture_connected_orientation_deg": 92.5,
        "end_reason": "after-breakdown", "steps": 48427, "wall_time_s": 238.7,
        "cycles_to_peak": 42421, "warnings": [],
    }
    (d / "summary.json").write_text(json.dumps(s))


def py(*args):
    return subprocess.run([sys.executable, *map(str, args)], capture_output=True, text=True)


def saturation_and_stress(tmp):
    sat = [row(sh, m, 1e6, 2.5e6, 5e-7, s, pb)
           for sh, m, pbs in ((0.0, 0.0, (2.0e6, 2.2e6)), (0.55, 0.554, (4.9e6, 5.1e6)))
           for s, pb in zip((1, 2), pbs)]
    sts = [row(0.55, m, sx, 2.5e6, 5e-7, s, pb)
           for sx, m, pbs in ((1e6, 0.552, (4.9e6, 5.1e6)), (2.5e6, 0.553, (7.0e6, 7.4e6)),
                              (5e6, 0.551, (6.4e6, 6.6e6)))
           for s, pb in zip((1, 2), pbs)]
    study(tmp / "sat", sat)
    study(tmp / "stress", sts)


def test_runs_assemble_into_a_study_that_the_tables_read(tmp_path):
    saturation_and_stress(tmp_path)
    run_dir(tmp_path / "q1e-7_s1", 1, 1e-7, 4.28e6)
    run_dir(tmp_path / "q1e-7_s2", 2, 1e-7, 4.9e6, broke=False)
    out = tmp_path / "rate"
    r = py(RUNS_TO_STUDY, out, "--rows-from", f"{tmp_path / 'sat'}:hydrate_saturation=0.55",
           tmp_path / "q1e-7_s1", tmp_path / "q1e-7_s2")
    assert r.returncode == 0, r.stderr
    rows = list(csv.DictReader(open(out / "study.csv")))
    assert [float(x["injection_rate_m3s"]) for x in rows] == [1e-7, 1e-7, 5e-7, 5e-7]
    assert [x["breakdown"] for x in rows] == ["true", "false", "true", "true"]
    assert float(rows[0]["breakdown_pressure_pa"]) == 4.28e6
    assert rows[1]["breakdown_pressure_pa"] == ""
    assert float(rows[0]["measured_saturation"]) == 0.556
    assert sigma_line(0.594, 1.7).strip() in (out / "study.md").read_text()

    t = py(STUDY_TABLES, tmp_path / "sat", tmp_path / "stress", out)
    assert t.returncode == 0, t.stderr
    lines = t.stdout.splitlines()
    # the rate table's 1e-7 point: one of two runs broke down, Pb over that one
    q7 = [ln for ln in lines if ln.startswith("| 0.55 | 1 | 2.5 | 1e-07 |")]
    assert len(q7) == 1 and "| 2 (1) | 4.28 ± 0.00 |" in q7[0], q7
    # Kirsch column at the point's mean measured Sh: sigma_t(0.556) - 2.5 + 3*1 MPa
    kirsch = 0.594 * math.exp(1.7 * 0.556) - 2.5 + 3.0
    assert f"| {kirsch:.2f} |" in q7[0], (q7[0], kirsch)
    # 4 + 6 + (1 of the 2 runs, and the 2 saturation rows) runs that broke down
    assert any(ln.startswith("Kirsch-form fit over the 13 runs of the 3 studies") for ln in lines), lines


def test_studies_with_different_sigma_t_fits_are_refused(tmp_path):
    saturation_and_stress(tmp_path)
    (tmp_path / "stress" / "study.md").write_text(sigma_line(0.569, 1.815))
    t = py(STUDY_TABLES, tmp_path / "sat", tmp_path / "stress")
    assert t.returncode != 0
    assert "different sigma_t(Sh) fits" in t.stderr


def test_a_bad_rows_from_filter_is_refused(tmp_path):
    saturation_and_stress(tmp_path)
    r = py(RUNS_TO_STUDY, tmp_path / "out", "--rows-from", f"{tmp_path / 'sat'}:hydrate_saturation=0.9")
    assert r.returncode != 0
    assert "no row" in r.stderr
