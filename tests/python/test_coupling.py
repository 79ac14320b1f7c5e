"""The well unit on its own (validators, FMU states, bad input) and coupled with the DEM unit
(examples/well_coupling.py and examples/well_container.py; issue 6)."""
import ctypes
import math
import pathlib
import subprocess
import sys

import fmpy
import pytest
from fmpy.validation import validate_fmu

from conftest import SMALL_CLI, run_cli
from fmu_helpers import ERROR, OK, Driver, status_of

ROOT = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "examples"))
import well_container  # noqa: E402
import well_coupling  # noqa: E402

# a longer, wider line: its storage is many times the DEM hole's, so the exchange has a
# stability limit within reach (docs/coupling.md)
LONG_WELL = {"well_length": 10.0, "true_vertical_depth": 10.0, "inner_diameter": 1.6e-3}


@pytest.fixture(scope="module")
def well_md(well_fmu_path):
    return fmpy.read_model_description(well_fmu_path)


@pytest.fixture(scope="module")
def well_dir(well_fmu_path, tmp_path_factory):
    return fmpy.extract(well_fmu_path, unzipdir=str(tmp_path_factory.mktemp("well")))


def test_well_fmu_passes_both_validators(well_fmu_path):
    assert validate_fmu(well_fmu_path) == []
    bindir = pathlib.Path(sys.executable).parent
    out = subprocess.run([str(bindir / "fmpy"), "validate", well_fmu_path], capture_output=True, text=True)
    assert "No problems found" in out.stdout + out.stderr, out.stdout + out.stderr
    out = subprocess.run([str(bindir / "fmutool"), "-input", well_fmu_path, "-check"],
                         capture_output=True, text=True)
    text = out.stdout + out.stderr
    assert out.returncode == 0 and "compliant with FMI-2.0" in text and "No semantic error" in text, text


def test_well_state_rollback_and_serialization_continue_exactly(well_md, well_dir):
    names = ["surface_pressure", "formation_rate", "delivered_volume", "stored_volume"]
    d = Driver(well_md, well_dir)
    d.init(pump_rate=1e-6)
    d.step(1e-5, 10)
    s = d.fmu.getFMUstate()
    d.set(bottomhole_pressure=2e5)
    d.step(1e-5, 10)
    a = d.get(*names)
    d.fmu.setFMUstate(s)
    d.t = 1e-4
    d.set(bottomhole_pressure=2e5)
    d.step(1e-5, 10)
    assert d.get(*names) == a
    blob = d.fmu.serializeFMUstate(s)
    e = Driver(well_md, well_dir, name="other")
    e.init()
    s2 = e.fmu.deSerializeFMUstate(blob)
    e.fmu.setFMUstate(s2)
    e.t = 1e-4
    e.set(bottomhole_pressure=2e5)
    e.step(1e-5, 10)
    assert e.get(*names) == a
    # the well's own balance, and the pressure balance along the column
    pumped, stored, delivered = e.get("pumped_volume", "stored_volume", "delivered_volume")
    assert abs(pumped - stored - delivered) <= 1e-12 * pumped
    p_s, head, friction = e.get("surface_pressure", "hydrostatic_head", "friction_loss")
    assert abs(p_s + head - friction - 2e5) < 1e-6 * 2e5
    e.fmu.freeFMUstate(s2)
    d.fmu.freeFMUstate(s)
    d.close()
    e.close()


def test_well_bad_input_is_refused_with_a_message(well_md, well_dir):
    d = Driver(well_md, well_dir)
    vr = d.vr
    assert status_of(lambda: d.fmu.doStep(0.0, 1e-4)) == ERROR  # before initialisation
    d.fmu.setupExperiment(startTime=0.0)
    d.fmu.enterInitializationMode()
    d.set(well_length=5.0, true_vertical_depth=8.0)
    assert status_of(lambda: d.fmu.exitInitializationMode()) == ERROR
    assert any("true_vertical_depth" in m and "range" in m for m in d.errors()), d.messages
    d.set(true_vertical_depth=5.0)
    d.fmu.exitInitializationMode()
    before = d.get("surface_pressure", "pump_rate")
    for x in (math.nan, math.inf, 2.0):
        assert status_of(lambda: d.fmu.setReal([vr["pump_rate"]], [x])) == ERROR
    assert any("pump_rate" in m for m in d.errors())
    assert status_of(lambda: d.fmu.setReal([vr["inner_diameter"]], [1e-3])) == ERROR  # fixed
    assert status_of(lambda: d.fmu.setReal([vr["surface_pressure"]], [1.0])) == ERROR  # output
    assert status_of(lambda: d.fmu.setReal([999], [1.0])) == ERROR
    assert status_of(lambda: d.fmu.getInteger([vr["pump_rate"]])) == ERROR
    assert status_of(lambda: d.fmu.doStep(1.0, 1e-4)) == ERROR  # wrong communication point
    assert status_of(lambda: d.fmu.doStep(0.0, -1e-4)) == ERROR
    assert d.get("surface_pressure", "pump_rate") == before
    # null pointers: an error status, no crash
    c = ctypes.c_void_p(d.fmu.component)
    null = ctypes.c_void_p(None)
    assert d.raw("fmi2GetReal")(c, null, ctypes.c_size_t(1), null) == ERROR
    assert d.raw("fmi2GetFMUstate")(c, null) == ERROR
    assert d.raw("fmi2SetFMUstate")(c, ctypes.c_void_p(12345)) == ERROR  # not one of its states
    assert d.raw("fmi2DoStep")(null, ctypes.c_double(0.0), ctypes.c_double(1e-4), ctypes.c_int(0)) == ERROR
    assert status_of(lambda: d.step(1e-4)) == OK  # still usable
    d.close()


@pytest.fixture(scope="module")
def coupled(fmu_path, well_fmu_path):
    return well_coupling.couple(dem_fmu=fmu_path, well_fmu=well_fmu_path)


def test_coupled_run_conserves_volume_and_balances_pressure(coupled):
    records, summary = coupled
    assert summary["steps"] > 50
    # the DEM integrates each step's rate on its own cycle grid, whose points lie up to one
    # cycle (dt = 1.96e-7 s for this sample) past the communication points: what it has
    # received differs from what the well delivered by at most dt*(sum |rate changes| + rate)
    dt = 2.5e-7
    variation = 0.0
    for a, r in zip([records[0]] + records, records):
        # the well: pumped = change of wellbore storage + delivered into the formation
        assert abs(r["pumped"] - r["well_stored"] - r["delivered"]) <= 1e-12 * max(r["pumped"], 1e-30)
        variation += abs(r["step_rate"] - a["step_rate"])
        bound = dt * (variation + abs(r["step_rate"])) + 1e-12 * r["delivered"]
        assert abs(r["dem_injected"] - r["delivered"]) <= bound, (r, bound)
        # bottom-hole pressure = surface pressure + hydrostatic head - friction loss
        bh = r["surface_pressure"] + r["hydrostatic_head"] - r["friction_loss"]
        assert abs(bh - r["bottomhole_pressure"]) <= 1e-6 * (1.0 + abs(r["bottomhole_pressure"]))
    last = records[-1]
    assert abs(last["pumped"] - last["well_stored"] - last["dem_injected"]) <= 1e-4 * last["pumped"]
    assert last["well_stored"] > 0 and last["delivered"] > 0.5 * last["pumped"]


def test_coupled_run_shows_breakdown_at_the_bottom_hole(coupled, tmp_path):
    records, summary = coupled
    assert summary["breakdown"] and summary["cracks"] > 0
    pb = summary["breakdown_pressure_pa"]
    # the same sample under the constant rate the well delivers in the end (1e-4 m^3/s per
    # metre; the example's DEM settings as CLI flags): the well's storage delays breakdown
    # without changing its pressure much (docs/coupling.md)
    alone = run_cli(SMALL_CLI + ["--rate", "1e-4", "--preset", "accurate", "--set", "fluid.kf_scale=0.01",
                                 "--dt-safety", "0.5"], tmp_path / "alone")
    assert alone["breakdown"]
    assert abs(pb / alone["breakdown_pressure_pa"] - 1) < 0.03, (pb, alone["breakdown_pressure_pa"])
    p = [r["bottomhole_pressure"] for r in records]
    t_peak = records[p.index(max(p))]["t"]
    assert t_peak > alone["breakdown_time_s"], (t_peak, alone["breakdown_time_s"])
    # the communication points see the peak (within the accepted jump) and the drop after it
    assert max(p) > pb - 1e5
    assert p[-1] < 0.9 * max(p)
    # the surface sees it too, through the column
    ps = [r["surface_pressure"] for r in records]
    k = p.index(max(p))
    assert ps[-1] < max(ps[k:]) - 0.05 * pb


def test_rollback_bounds_the_pressure_jump(coupled):
    records, summary = coupled
    assert summary["retries"] > 0  # the tolerance was exceeded somewhere and the step retried
    for a, b in zip(records, records[1:]):
        if b["h"] > 2.5e-7 * 1.0001:
            assert abs(b["bottomhole_pressure"] - a["bottomhole_pressure"]) <= 1e5


def test_exchange_stability_limit_matches_the_linear_prediction(fmu_path, well_fmu_path):
    res = well_coupling.scan([4e-5, 8e-5], 1.2e-3, dem_fmu=fmu_path, well_fmu=well_fmu_path,
                             well_params=LONG_WELL)
    stable, unstable = res["rows"]
    assert stable["predicted_stable"] and stable["stable"], stable
    assert not unstable["predicted_stable"] and not unstable["stable"], unstable


def test_container_fmu_of_the_coupling_runs_in_fmpy(fmu_path, well_fmu_path, tmp_path):
    fmu, _ = well_container.build(tmp_path, 1e-5, dict(well_coupling.SMALL_SAMPLE),
                                  dem_fmu=fmu_path, well_fmu=well_fmu_path)
    assert validate_fmu(str(fmu)) == []
    res = well_container.simulate(fmu, 0.02, 1e-5, 1e-6)
    last = res[-1]
    assert last["breakdown"] and last["crack_count"] > 0
    pumped, stored, delivered = last["pumped_volume"], last["stored_volume"], last["delivered_volume"]
    assert abs(pumped - stored - delivered) <= 1e-12 * pumped
    # the container exchanges instantaneous rates: the DEM's volume is off by the exchange's
    # O(step) error (a few percent at 1e-5 s; examples/well_coupling.py exchanges volumes)
    dem = last["dem_injected_volume"] * 0.01
    assert abs(dem - delivered) < 0.1 * delivered
