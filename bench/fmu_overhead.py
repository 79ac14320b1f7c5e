"""Benchmark: the FMU driven through fmpy at a 1e-4 s communication step against the native
run of the same scene (issue 4), and the FMU's initialisation time.

    target/venv/bin/python bench/fmu_overhead.py [--stop 1e-3] [--step 1e-4]

Runs the default hf scene (the paper's defaults, default preset) for --stop seconds of
injection: once natively (`hbsfrac run --t-max STOP`), once as the FMU stepped by fmpy's
FMU2Slave at --step, with the same parameters, --repeat times each, alternating (the
fastest of each counts). Reports stepping wall time of each (setup
excluded: the native summary's setup_time_s, the FMU's instantiate-to-exitInitializationMode
time), the overhead ratio, the initialisation time with an empty user cache (the sample
read from the FMU's resources) and with a warm one, and the final injection pressure and
crack count of both (the native run ends at the first cycle boundary at or after t_max, the
FMU at the boundary nearest the last communication point, so they can be one cycle apart).
Writes docs/bench/fmu_overhead.json.
"""
import argparse
import json
import os
import pathlib
import subprocess
import sys
import tempfile
import time

import fmpy
from fmpy.fmi2 import FMU2Slave

ROOT = pathlib.Path(__file__).resolve().parents[1]
BIN = ROOT / "target" / "release" / "hbsfrac"
FMU = ROOT / "target" / "fmu" / "hbsfrac.fmu"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--stop", type=float, default=1e-3)
    ap.add_argument("--step", type=float, default=1e-4)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--repeat", type=int, default=2, help="runs of each; the fastest counts")
    a = ap.parse_args()
    if not FMU.is_file():
        subprocess.run([str(BIN), "fmu", "--out", str(FMU)], check=True)
    md = fmpy.read_model_description(str(FMU))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unz = fmpy.extract(str(FMU))

    def native():
        out = tempfile.mkdtemp()
        t0 = time.perf_counter()
        subprocess.run([str(BIN), "run", "--quiet", "--threads", str(a.threads), "--t-max",
                        str(a.stop), "--out", out], check=True)
        total = time.perf_counter() - t0
        s = json.loads((pathlib.Path(out) / "summary.json").read_text())
        return s["wall_time_s"] - s["setup_time_s"], total, s

    def instance(name):
        f = FMU2Slave(guid=md.guid, unzipDirectory=unz, modelIdentifier="hbsfrac", instanceName=name)
        t0 = time.perf_counter()
        f.instantiate()
        f.setupExperiment(startTime=0.0)
        f.setInteger([vr["threads"]], [a.threads])
        f.enterInitializationMode()
        f.exitInitializationMode()
        return f, time.perf_counter() - t0

    # initialisation with an empty user cache: the shipped sample
    old = os.environ.get("HBSFRAC_CACHE_DIR")
    os.environ["HBSFRAC_CACHE_DIR"] = tempfile.mkdtemp()
    f, init_shipped = instance("cold")
    f.terminate()
    f.freeInstance()
    if old is None:
        del os.environ["HBSFRAC_CACHE_DIR"]
    else:
        os.environ["HBSFRAC_CACHE_DIR"] = old

    def fmu():
        f, init_warm = instance("bench")
        n = int(round(a.stop / a.step))
        t = 0.0
        t0 = time.perf_counter()
        for k in range(n):
            f.doStep(currentCommunicationPoint=t, communicationStepSize=a.step)
            t = (k + 1) * a.step
            f.getReal([vr["injection_pressure"], vr["wall_stress_x"], vr["wall_stress_y"]])
            f.getInteger([vr["crack_count"]])
        stepping = time.perf_counter() - t0
        p = f.getReal([vr["injection_pressure"]])[0]
        cracks = f.getInteger([vr["crack_count"]])[0]
        f.terminate()
        f.freeInstance()
        return stepping, init_warm, p, cracks

    nat, fm = [], []
    for _ in range(a.repeat):
        nat.append(native())
        fm.append(fmu())
    native_step, native_total, s = min(nat, key=lambda r: r[0])
    fmu_step, init_warm, p, cracks = min(fm, key=lambda r: r[0])
    res = {
        "scene": "hf default (10 mm, Sh 0.55, default preset)",
        "injection_time_s": a.stop,
        "communication_step_s": a.step,
        "threads": a.threads,
        "repeats": a.repeat,
        "native_stepping_all_s": [r[0] for r in nat],
        "fmu_stepping_all_s": [r[0] for r in fm],
        "native_steps": s["steps"],
        "native_stepping_s": native_step,
        "native_total_process_s": native_total,
        "fmu_stepping_s": fmu_step,
        "overhead_ratio": fmu_step / native_step - 1.0,
        "fmu_init_shipped_sample_s": init_shipped,
        "fmu_init_warm_cache_s": init_warm,
        "native_final_pressure_pa": s["final_pressure_pa"],
        "fmu_final_pressure_pa": p,
        "native_cracks": s["cracks"]["total"],
        "fmu_cracks": cracks,
        "commit": s["provenance"]["commit"],
    }
    print(json.dumps(res, indent=2))
    d = ROOT / "docs" / "bench"
    d.mkdir(parents=True, exist_ok=True)
    (d / "fmu_overhead.json").write_text(json.dumps(res, indent=2) + "\n")


if __name__ == "__main__":
    sys.exit(main())
