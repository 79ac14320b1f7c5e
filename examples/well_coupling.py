#!/usr/bin/env python3
"""Co-simulation of the well unit and the hbsfrac DEM unit: a master on fmpy.

The pump drives the well (hbsfrac_well.fmu); the well feeds the DEM's injection hole
(hbsfrac.fmu) through its line resistance, and the DEM answers the injection (bottom-hole)
pressure. Each communication step, Gauss-Seidel, well first:

  1. both units' states are saved (fmi2GetFMUstate);
  2. the well steps with the bottom-hole pressure of the step's start held, and reports the
     volume it delivered into the formation over the step;
  3. the DEM steps with that volume as its rate (per metre of thickness: / formation_thickness),
     so the two units exchange the same fluid volume (to the DEM's cycle grid, a few parts
     in a million: docs/coupling.md);
  4. if the bottom-hole pressure jumped by more than --tol over the step, both units are
     restored (fmi2SetFMUstate) and the step is retried at half the size; a step whose jump is
     well under the tolerance lets the next one grow (to --max-step).

It writes DIR/coupling.csv and DIR/coupling.png (surface and bottom-hole pressure, rates,
cracks against time) and prints a summary as the last line (JSON). The coupling's stability
limit (fixed steps, no rollback): --scan H1,H2,... (docs/coupling.md).

    target/venv/bin/python examples/well_coupling.py --out out/coupling
"""
import argparse
import json
import math
import os
import pathlib
import shutil
import sys
import tempfile

import fmpy
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2Terminated,
)

ROOT = pathlib.Path(__file__).resolve().parents[1]
DEM_FMU = ROOT / "target" / "fmu" / "hbsfrac.fmu"
WELL_FMU = ROOT / "target" / "fmu" / "hbsfrac_well.fmu"

# A 4 mm hydrate-free sample of a tight sediment (k0 = 1e-15 m^2), which breaks down within a
# few milliseconds (docs/fluid.md); at the paper's default k0 = 1e-13 the injection leaks off.
# the tight 4 mm test sample; Kf x 0.01 and dt safety 0.5 with density scaling to the median
# grain's step (the `accurate` preset with those two overrides: the default preset before the
# accuracy benchmark picked `balanced`), the configuration docs/coupling.md analyses. (The
# presets `balanced` and `fast` scale density to the slowest grain's step, and the added
# inertia makes the hole look stiffer over a short exchange step: docs/coupling.md.)
SMALL_SAMPLE = {"width": 4e-3, "height": 4e-3, "hydrate_saturation": 0.0, "k0": 1e-15, "threads": 1,
                "preset": 2, "kf_scale": 0.01, "dt_safety": 0.5}

OK, WARNING, DISCARD, ERROR = 0, 1, 2, 3


class CouplingError(RuntimeError):
    pass


class Unit:
    """One FMU instance through fmpy's FMU2Slave, with named access and its log kept."""

    def __init__(self, path, name, unzipdir=None):
        self.path = str(path)
        self.tmp = None
        if unzipdir is None:
            self.tmp = tempfile.mkdtemp(prefix=f"{name}-")
            unzipdir = self.tmp
        self.dir = fmpy.extract(self.path, unzipdir=unzipdir)
        self.md = fmpy.read_model_description(self.dir)
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.log = []

        def logger(env, instance, status, category, message):
            self.log.append((status, category.decode(), message.decode()))

        self._logger = fmi2CallbackLoggerTYPE(logger)
        cb = fmi2CallbackFunctions()
        cb.logger = self._logger
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE()
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE()
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.dir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier,
                             instanceName=name)
        self.fmu.instantiate(callbacks=cb)
        self.name = name

    def set(self, **values):
        for k, x in values.items():
            v = self.vars.get(k)
            if v is None:
                raise CouplingError(f"{self.name}: no variable {k!r}")
            if v.type == "Real":
                self.fmu.setReal([v.valueReference], [float(x)])
            elif v.type in ("Integer", "Enumeration"):
                self.fmu.setInteger([v.valueReference], [int(x)])
            else:
                self.fmu.setBoolean([v.valueReference], [bool(x)])

    def get(self, *names):
        out = []
        for k in names:
            v = self.vars[k]
            if v.type == "Real":
                out.append(self.fmu.getReal([v.valueReference])[0])
            elif v.type in ("Integer", "Enumeration"):
                out.append(self.fmu.getInteger([v.valueReference])[0])
            else:
                out.append(bool(self.fmu.getBoolean([v.valueReference])[0]))
        return out[0] if len(out) == 1 else out

    def init(self, params, inputs=None):
        self.fmu.setupExperiment(startTime=0.0)
        self.set(**params)
        self.fmu.enterInitializationMode()
        self.set(**(inputs or {}))
        self.fmu.exitInitializationMode()

    def step(self, t, h):
        """doStep; its status (Discard and Error are returned, not raised)."""
        try:
            self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
            return OK
        except FMICallException as e:
            return e.status

    def terminated(self):
        try:
            return bool(self.fmu.getBooleanStatus(fmi2Terminated))
        except FMICallException:
            return False

    def last_error(self):
        for status, _, msg in reversed(self.log):
            if status >= DISCARD:
                return msg
        return ""

    def close(self):
        try:
            self.fmu.terminate()
        except FMICallException:
            pass
        self.fmu.freeInstance()
        if self.tmp:
            shutil.rmtree(self.tmp, ignore_errors=True)


def couple(dem_fmu=DEM_FMU, well_fmu=WELL_FMU, dem_params=None, well_params=None,
           pump_rate=1e-6, sigma_x=1e6, sigma_y=2.5e6, stop=0.02, step=5e-6,
           max_step=4e-5, min_step=2.5e-7, tol=1e5, adaptive=True, verbose=False):
    """Run the coupled simulation; returns (records, summary).

    pump_rate is a number (m^3/s) or a function of time. tol is the largest accepted jump of
    the bottom-hole pressure over one step (Pa). With adaptive=False every step has the size
    `step` and nothing is retried (for the stability scan); the run stops at the first step a
    unit refuses.
    """
    rate_of = pump_rate if callable(pump_rate) else (lambda t, q=pump_rate: q)
    dem = Unit(dem_fmu, "dem")
    well = Unit(well_fmu, "well")
    try:
        dem.init(dict(SMALL_SAMPLE if dem_params is None else dem_params),
                 {"injection_rate": 0.0, "sigma_x": sigma_x, "sigma_y": sigma_y})
        p_bh = dem.get("injection_pressure")
        well.init(dict(well_params or {}), {"pump_rate": rate_of(0.0), "bottomhole_pressure": p_bh})
        thickness = well.get("formation_thickness")
        t, h = 0.0, step
        records = [record(0.0, 0.0, dem, well, thickness)]
        retries = steps = 0
        end = "stop time"
        while t < stop * (1 - 1e-12):
            h = min(h, stop - t)
            saved = (dem.fmu.getFMUstate(), well.fmu.getFMUstate())
            well.set(pump_rate=rate_of(t), bottomhole_pressure=p_bh)
            v0 = well.get("delivered_volume")
            if well.step(t, h) != OK:
                raise CouplingError(f"well step at t = {t} failed: {well.last_error()}")
            q = (well.get("delivered_volume") - v0) / h  # mean rate into the formation
            problem = None
            # negative: flow back out of the hole (the DEM's rate input allows it)
            dem.set(injection_rate=q / thickness)
            s = dem.step(t, h)
            if s == DISCARD and dem.terminated():
                # the scene ended by its end rule inside this step: the run ends at the
                # last communication point, both units restored to it
                end = "DEM end rule"
                dem.fmu.setFMUstate(saved[0])
                well.fmu.setFMUstate(saved[1])
                well.set(bottomhole_pressure=p_bh)
                free(dem, well, saved)
                break
            if s != OK:
                problem = f"the DEM refused the step: {dem.last_error()}"
            else:
                jump = abs(dem.get("injection_pressure") - p_bh)
                if adaptive and jump > tol:
                    problem = f"bottom-hole pressure jump {jump:.3e} Pa > tol"
            if problem:
                if not adaptive or h <= min_step * (1 + 1e-9):
                    free(dem, well, saved)
                    raise CouplingError(f"t = {t:.6e}, step {h:.3e}: {problem}")
                dem.fmu.setFMUstate(saved[0])
                well.fmu.setFMUstate(saved[1])
                free(dem, well, saved)
                h = max(h / 2, min_step)
                retries += 1
                if verbose:
                    print(f"  retry t = {t:.6e} at h = {h:.3e}: {problem}", file=sys.stderr)
                continue
            free(dem, well, saved)
            t += h
            steps += 1
            p_new = dem.get("injection_pressure")
            jump = abs(p_new - p_bh)
            p_bh = p_new
            well.set(bottomhole_pressure=p_bh)
            records.append(record(t, q, dem, well, thickness, h))
            if adaptive and jump < tol / 4:
                h = min(1.5 * h, max_step)
        last = records[-1]
        summary = {
            "end": end,
            "time_s": t,
            "steps": steps,
            "retries": retries,
            "breakdown": last["breakdown"],
            "breakdown_pressure_pa": dem.get("breakdown_pressure"),
            "max_surface_pressure_pa": max(r["surface_pressure"] for r in records),
            "pumped_m3": last["pumped"],
            "well_stored_m3": last["well_stored"],
            "delivered_m3": last["delivered"],
            "dem_injected_m3": last["dem_injected"],
            "cracks": last["cracks"],
            "formation_thickness_m": thickness,
            "wellbore_storage_m3_per_pa": well.get("wellbore_storage"),
            "laminar_resistance_pa_s_per_m3": well.get("laminar_resistance"),
            "hydrostatic_head_pa": well.get("hydrostatic_head"),
        }
        return records, summary
    except FMICallException as e:
        raise CouplingError(f"{e}: {dem.last_error() or well.last_error()}") from e
    finally:
        dem.close()
        well.close()


def free(dem, well, saved):
    dem.fmu.freeFMUstate(saved[0])
    well.fmu.freeFMUstate(saved[1])


def record(t, q_step, dem, well, thickness, h=0.0):
    """The exchanged values at a communication point (the well's bottom-hole input already set
    to the DEM's pressure, so the well's pressure balance is evaluated at this instant)."""
    p_s, q_f, friction, head, pumped, stored, delivered, q_pump = well.get(
        "surface_pressure", "formation_rate", "friction_loss", "hydrostatic_head",
        "pumped_volume", "stored_volume", "delivered_volume", "pump_rate")
    p_bh, injected, cracks, tensile, shear, breakdown = dem.get(
        "injection_pressure", "injected_volume", "crack_count", "tensile_cracks",
        "shear_cracks", "breakdown")
    return {
        "t": t, "h": h, "pump_rate": q_pump, "surface_pressure": p_s,
        "bottomhole_pressure": p_bh, "friction_loss": friction, "hydrostatic_head": head,
        "formation_rate": q_f, "step_rate": q_step, "pumped": pumped, "well_stored": stored,
        "delivered": delivered, "dem_injected": injected * thickness, "cracks": cracks,
        "tensile": tensile, "shear": shear, "breakdown": bool(breakdown),
    }


def write_csv(records, path):
    keys = list(records[0].keys())
    with open(path, "w") as f:
        f.write(",".join(keys) + "\n")
        for r in records:
            f.write(",".join(repr(float(r[k])) if not isinstance(r[k], bool) else str(int(r[k]))
                             for k in keys) + "\n")


def plot(records, summary, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = [r["t"] * 1e3 for r in records]
    fig, ax = plt.subplots(3, 1, figsize=(7, 8), sharex=True)
    ax[0].plot(t, [r["surface_pressure"] / 1e6 for r in records], label="surface")
    ax[0].plot(t, [r["bottomhole_pressure"] / 1e6 for r in records], label="bottom hole (DEM)")
    ax[0].set_ylabel("pressure (MPa)")
    ax[0].legend()
    ax[1].plot(t, [r["pump_rate"] * 1e6 for r in records], label="pump")
    ax[1].step(t, [r["step_rate"] * 1e6 for r in records], where="pre", label="into the formation")
    ax[1].set_ylabel("rate (cm$^3$/s)")
    ax[1].legend()
    ax[2].plot(t, [r["cracks"] for r in records], label="all")
    ax[2].plot(t, [r["tensile"] for r in records], label="tensile")
    ax[2].plot(t, [r["shear"] for r in records], label="shear")
    ax[2].set_ylabel("microcracks")
    ax[2].set_xlabel("time (ms)")
    ax[2].legend()
    bd = next((r["t"] * 1e3 for r in records if r["breakdown"]), None)
    if bd is not None:
        for a in ax:
            a.axvline(bd, color="k", lw=0.8, ls=":")
        ax[0].annotate(f"breakdown (Pb = {summary['breakdown_pressure_pa'] / 1e6:.2f} MPa)",
                       (bd, summary["breakdown_pressure_pa"] / 1e6), fontsize=8, ha="right",
                       xytext=(-4, 6), textcoords="offset points")
    fig.suptitle("Well unit + DEM unit (examples/well_coupling.py)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def flips(records):
    """The fraction of the bottom-hole pressure's successive increments that change sign
    (0 for a monotone rise, 1 for a zig-zag)."""
    p = [r["bottomhole_pressure"] for r in records[1:]]
    d = [b - a for a, b in zip(p, p[1:])]
    return sum(1 for a, b in zip(d, d[1:]) if a * b < 0) / max(1, len(d) - 1)


def growth(records):
    """How the zig-zag of the bottom-hole pressure develops: the mean second difference
    |p[n+1] - 2 p[n] + p[n-1]| over the last third of the steps over that over the first
    third. An unstable exchange grows it geometrically; a stable one lets it decay or stay at
    the level of the grains' own pressure noise."""
    p = [r["bottomhole_pressure"] for r in records[1:]]
    d2 = [abs(c - 2 * b + a) for a, b, c in zip(p, p[1:], p[2:])]
    if len(d2) < 6:
        return None  # too few steps to tell
    n = len(d2) // 3
    first, last = sum(d2[:n]) / n, sum(d2[-n:]) / n
    return last / first if first > 0 else math.inf


def dem_compliance(dem_fmu, dem_params, h, thickness, q=1e-4, sigma_x=1e6, sigma_y=2.5e6):
    """The DEM hole's storage seen over one step h (m^3/Pa, for the formation thickness):
    the volume injected at a constant rate q (per metre) from rest over h, divided by the
    pressure rise it caused beyond that of the same step without injection (the grains' own
    motion moves the hole pressure too; the unit is deterministic, so the difference removes
    it). It includes the fluid in the hole, the hole wall's compliance and the pores the
    pressure reaches within h, so it grows with h."""
    rise = []
    for rate in (q, 0.0):
        dem = Unit(dem_fmu, "probe")
        try:
            dem.init(dict(dem_params), {"injection_rate": rate, "sigma_x": sigma_x, "sigma_y": sigma_y})
            p0 = dem.get("injection_pressure")
            if dem.step(0.0, h) != OK:
                raise CouplingError(f"compliance probe: {dem.last_error()}")
            rise.append(dem.get("injection_pressure") - p0)
        finally:
            dem.close()
    return q * h * thickness / (rise[0] - rise[1])


def predicted_factor(h, storage, resistance, compliance):
    """The growth factor per step of the exchange's one non-conserved mode, from the linear
    (laminar) analysis in docs/coupling.md: 1 - (1 + C_w/C_d)*(1 - exp(-h/(R*C_w))); the
    exchange is stable while it is above -1."""
    tau = resistance * storage
    return 1.0 - (1.0 + storage / compliance) * (1.0 - math.exp(-h / tau))


def scan(steps, stop, **kw):
    """Fixed-step couplings, no rollback: for each step size, stable or not, beside the
    linear prediction from the well's storage and resistance and the DEM's compliance."""
    well = Unit(kw.get("well_fmu", WELL_FMU), "well-probe")
    well.init(dict(kw.get("well_params") or {}), {})
    storage, resistance, thickness = well.get("wellbore_storage", "laminar_resistance",
                                              "formation_thickness")
    well.close()
    dem_params = dict(SMALL_SAMPLE if kw.get("dem_params") is None else kw["dem_params"])
    rows = []
    for h in steps:
        c = dem_compliance(kw.get("dem_fmu", DEM_FMU), dem_params, h, thickness,
                           sigma_x=kw.get("sigma_x", 1e6), sigma_y=kw.get("sigma_y", 2.5e6))
        g = predicted_factor(h, storage, resistance, c)
        row = {"step_s": h, "dem_compliance_m3_per_pa": c, "predicted_factor": g,
               "predicted_stable": g > -1.0}
        try:
            records, _ = couple(step=h, stop=stop, adaptive=False, **kw)
            g_run, f_run = growth(records), flips(records)
            # unstable: the zig-zag grows, or it has taken over (a saturated instability)
            row.update(completed=True, growth=g_run, flips=f_run, stable=(g_run is None or g_run < 3.0) and f_run < 0.6,
                       p_bh_end_pa=records[-1]["bottomhole_pressure"], detail="")
        except CouplingError as e:
            row.update(completed=False, growth=None, flips=None, stable=False, p_bh_end_pa=None,
                       detail=str(e))
        rows.append(row)
    return {"wellbore_storage_m3_per_pa": storage, "laminar_resistance_pa_s_per_m3": resistance,
            "time_constant_s": storage * resistance, "formation_thickness_m": thickness,
            "rows": rows}


def parse_kv(items):
    out = {}
    for it in items or []:
        k, _, v = it.partition("=")
        if not _:
            raise SystemExit(f"error: expected NAME=VALUE, got {it!r}")
        out[k] = float(v)
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--dem", default=str(DEM_FMU), help="the hbsfrac DEM FMU")
    ap.add_argument("--well", default=str(WELL_FMU), help="the well FMU")
    ap.add_argument("--out", default="out/coupling", help="output directory")
    ap.add_argument("--pump-rate", type=float, default=1e-6, help="pump rate (m^3/s)")
    ap.add_argument("--stop", type=float, default=0.02, help="stop time (s); the DEM's end rule may end earlier")
    ap.add_argument("--step", type=float, default=5e-6, help="first communication step (s)")
    ap.add_argument("--max-step", type=float, default=4e-5)
    ap.add_argument("--min-step", type=float, default=2.5e-7)
    ap.add_argument("--tol", type=float, default=1e5, help="largest bottom-hole pressure jump per step (Pa)")
    ap.add_argument("--sigma-x", type=float, default=1e6)
    ap.add_argument("--sigma-y", type=float, default=2.5e6)
    ap.add_argument("--paper-sample", action="store_true",
                    help="the DEM's own defaults (10 mm, Sh 0.55, k0 1e-13: leaks off, slow) instead of the small tight sample")
    ap.add_argument("--dem-param", action="append", metavar="NAME=VALUE", help="a DEM parameter (repeatable)")
    ap.add_argument("--well-param", action="append", metavar="NAME=VALUE", help="a well parameter (repeatable)")
    ap.add_argument("--scan", help="comma-separated fixed step sizes: the stability scan (no rollback)")
    ap.add_argument("-v", "--verbose", action="store_true")
    a = ap.parse_args(argv)
    dem_params = {} if a.paper_sample else dict(SMALL_SAMPLE)
    dem_params.update(parse_kv(a.dem_param))
    kw = dict(dem_fmu=a.dem, well_fmu=a.well, dem_params=dem_params,
              well_params=parse_kv(a.well_param), pump_rate=a.pump_rate,
              sigma_x=a.sigma_x, sigma_y=a.sigma_y)
    out = pathlib.Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    if a.scan:
        res = scan([float(x) for x in a.scan.split(",")], a.stop, **kw)
        print(f"well: storage {res['wellbore_storage_m3_per_pa']:.3e} m3/Pa, resistance "
              f"{res['laminar_resistance_pa_s_per_m3']:.3e} Pa s/m3, tau {res['time_constant_s']:.3e} s")
        for r in res["rows"]:
            print(f"h = {r['step_s']:.2e} s: DEM compliance {r['dem_compliance_m3_per_pa']:.3e} m3/Pa,"
                  f" predicted factor {r['predicted_factor']:+.3f}"
                  f" ({'stable' if r['predicted_stable'] else 'unstable'}); run:"
                  f" {'stable' if r['stable'] else 'UNSTABLE'} (zig-zag growth {r['growth']}, sign changes {r['flips']}) {r['detail']}")
        (out / "scan.json").write_text(json.dumps(res, indent=1))
        print(json.dumps(res))
        return 0
    try:
        records, summary = couple(stop=a.stop, step=a.step, max_step=a.max_step,
                                  min_step=a.min_step, tol=a.tol, verbose=a.verbose, **kw)
    except CouplingError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    write_csv(records, out / "coupling.csv")
    plot(records, summary, out / "coupling.png")
    (out / "summary.json").write_text(json.dumps(summary, indent=1))
    print(f"wrote {out / 'coupling.csv'}, {out / 'coupling.png'}, {out / 'summary.json'}", file=sys.stderr)
    print(json.dumps(summary))
    return 0


if __name__ == "__main__":
    sys.exit(main())
