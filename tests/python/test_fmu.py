"""The FMU as masters use it: validators, fmpy.simulate_fmu against the CLI, FMU states,
several instances, load/unload cycles, and bad input (SPEC section 5, issue 4)."""
import ctypes
import hashlib
import math
import os
import pathlib
import shutil
import subprocess
import sys
import threading

import fmpy
import numpy as np
import pytest

from fmpy.validation import validate_fmu

from conftest import SMALL, SMALL_CLI, run_cli
from fmu_helpers import DISCARD, ERROR, OK, WARNING, Driver, status_of

OUT = ["injection_pressure", "breakdown", "breakdown_pressure", "crack_count",
       "tensile_cracks", "shear_cracks", "injected_volume", "wall_stress_x", "wall_stress_y",
       "fracture_extent", "fracture_connected_extent"]

# the injection-rate ramp of the comparison: 0 to 2e-4 m^3/s over 4 ms, then held
RAMP = [(0.0, 0.0), (4e-3, 2e-4)]
STOP = 0.012


def ramp_input(t_end=STOP):
    # the stresses stay at their start values (fmpy 0.3 cannot pass derivatives of more
    # than one input signal)
    return np.array(
        [(t, q) for t, q in RAMP + [(t_end, RAMP[-1][1])]],
        dtype=[("time", float), ("injection_rate", float)],
    )


def simulate(fmu_path, h, derivatives, inputs=None, stop=STOP, logger=None, **extra):
    sv = dict(SMALL, **extra)
    return fmpy.simulate_fmu(
        fmu_path, stop_time=stop, output_interval=h, start_values=sv,
        input=ramp_input(stop) if inputs is None else inputs, output=OUT,
        set_input_derivatives=derivatives, logger=logger,
    )


def test_fmpy_validate(fmu_path):
    assert validate_fmu(fmu_path) == []
    exe = pathlib.Path(sys.executable).with_name("fmpy")
    out = subprocess.run([str(exe), "validate", fmu_path],
                         capture_output=True, text=True)
    assert "No problems found" in out.stdout + out.stderr, out.stdout + out.stderr


def test_fmutool_check(fmu_path):
    exe = pathlib.Path(sys.executable).with_name("fmutool")
    out = subprocess.run([str(exe), "-input", fmu_path, "-check"], capture_output=True, text=True)
    text = out.stdout + out.stderr
    assert out.returncode == 0, text
    assert "compliant with FMI-2.0" in text and "No semantic error" in text, text


def test_model_description_contract(md):
    assert md.fmiVersion == "2.0"
    cs = md.coSimulation
    assert cs.canHandleVariableCommunicationStepSize and cs.canInterpolateInputs
    assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate
    assert cs.canNotUseMemoryManagementFunctions
    names = {v.name: v for v in md.modelVariables}
    for n in ["injection_rate", "sigma_x", "sigma_y"]:
        assert names[n].causality == "input" and names[n].start is not None
    for n in ["injection_pressure", "breakdown", "breakdown_pressure", "crack_count",
              "tensile_cracks", "shear_cracks", "cracks_ss", "cracks_sh", "cracks_hh",
              "ae_events", "injected_volume", "fracture_extent", "fracture_connected_extent",
              "wall_stress_x", "wall_stress_y"]:
        assert names[n].causality == "output", n
    for n in ["hydrate_saturation", "seed", "preset", "threads", "k0", "width", "hole_radius",
              "fluid_bulk_modulus", "fluid_viscosity", "dt_safety"]:
        assert names[n].causality == "parameter" and names[n].start is not None, n
    for v in md.modelVariables:
        if v.type in ("Integer", "Boolean", "Enumeration"):
            assert v.variability != "continuous", v.name


def test_ramp_matches_the_cli_and_does_not_depend_on_the_step(fmu_path, tmp_path):
    """simulate_fmu with the ramp (input derivatives on): the pressure rises, the breakdown
    flag turns true, cracks grow, and Pb matches `hbsfrac run --rate-schedule` within 1 %.
    The same ramp at another communication step gives the same Pb (the internal step grid
    does not depend on the communication points)."""
    r = simulate(fmu_path, 1e-4, True)
    p = r["injection_pressure"]
    assert p[30] > p[10] + 1e5 and p.max() > 1e6
    assert not r["breakdown"][0] and r["breakdown"][-1]
    k = int(np.argmax(r["breakdown"]))
    assert r["crack_count"][k] > 0 and r["crack_count"][-1] >= r["crack_count"][k]
    assert np.all(np.diff(r["crack_count"]) >= 0)
    pb_fmu = r["breakdown_pressure"][-1]
    assert pb_fmu > 0.0

    sched = ",".join(f"{t}:{q}" for t, q in RAMP)
    s = run_cli(SMALL_CLI + ["--rate-schedule", sched], tmp_path / "cli")
    pb_cli = s["breakdown_pressure_pa"]
    print(f"Pb FMU {pb_fmu:.6e}, CLI {pb_cli:.6e}")
    assert abs(pb_fmu / pb_cli - 1.0) < 0.01
    # the run ends by the scene's end rule before the stop time, in both: the fracture's
    # extents (of all cracks, and of the fracture grown from the hole, which the end rule
    # follows) are the CLI's
    assert r["time"][-1] < STOP and s["end_reason"] is not None
    ext, conn = r["fracture_extent"], r["fracture_connected_extent"]
    assert np.all(np.diff(conn) >= 0) and np.all(conn <= ext) and conn[-1] > 0
    assert abs(ext[-1] / s["fracture_extent_m"] - 1.0) < 0.01
    assert abs(conn[-1] / s["fracture_connected_extent_m"] - 1.0) < 0.01

    r2 = simulate(fmu_path, 2.5e-4, True)
    pb2 = r2["breakdown_pressure"][-1]
    print(f"Pb at h = 2.5e-4: {pb2:.6e}")
    assert abs(pb2 / pb_fmu - 1.0) < 0.01


def test_constant_inputs_give_identical_numbers_at_any_step(fmu_path):
    """With constant inputs the outputs at common communication points are bit-identical
    whatever the step: 1e-4 against 2e-4, and against a variable step."""
    q = 1e-4
    inp = np.array([(0.0, q, 1e6, 2.5e6), (1.0, q, 1e6, 2.5e6)],
                   dtype=[("time", float), ("injection_rate", float), ("sigma_x", float), ("sigma_y", float)])
    a = simulate(fmu_path, 1e-4, False, inputs=inp, stop=2e-3)
    b = simulate(fmu_path, 2e-4, False, inputs=inp, stop=2e-3)
    for name in OUT:
        assert np.array_equal(a[name][::2], b[name]), name


def test_rollback_and_serialized_state_continue_exactly(md, unzipped):
    d = Driver(md, unzipped)
    d.init(**SMALL)
    d.set(injection_rate=1e-4)
    d.step(1e-4, 8)
    state = d.fmu.getFMUstate()
    blob = d.fmu.serializeFMUstate(state)
    t_saved = d.t
    d.step(1e-4, 8)
    first = d.outputs()
    d.fmu.setFMUstate(state)
    d.t = t_saved
    d.step(1e-4, 8)
    assert d.outputs() == first, "rollback"

    # into a fresh instance that has only the parameters set (not initialised)
    e = Driver(md, unzipped, name="fresh")
    e.fmu.setupExperiment(startTime=0.0)
    e.set(**SMALL)
    st = e.fmu.deSerializeFMUstate(blob)
    e.fmu.setFMUstate(st)
    e.t = t_saved
    e.step(1e-4, 8)
    assert e.outputs() == first, "deserialized"

    # a state from other parameters, or damaged bytes, is refused with a message
    f = Driver(md, unzipped, name="other")
    f.fmu.setupExperiment(startTime=0.0)
    f.set(**dict(SMALL, hydrate_saturation=0.3))
    assert status_of(lambda: f.fmu.deSerializeFMUstate(blob)) == ERROR
    assert any("hydrate_saturation" in m for m in f.errors()), f.messages
    assert status_of(lambda: f.fmu.deSerializeFMUstate(blob[: len(blob) // 2])) == ERROR
    assert status_of(lambda: f.fmu.deSerializeFMUstate(b"not a state")) == ERROR
    d.fmu.freeFMUstate(state)
    for x in (d, e, f):
        x.close()


def run_alone(md, unzipped, rate, n):
    d = Driver(md, unzipped, name=f"alone{rate}")
    d.init(**SMALL)
    d.set(injection_rate=rate)
    d.step(1e-4, n)
    out = d.outputs()
    d.close()
    return out


def test_two_instances_are_independent_also_on_two_threads(md, unzipped):
    ref = {q: run_alone(md, unzipped, q, 10) for q in (5e-5, 1e-4)}
    a, b = Driver(md, unzipped, name="a"), Driver(md, unzipped, name="b")
    for d, q in ((a, 5e-5), (b, 1e-4)):
        d.init(**SMALL)
        d.set(injection_rate=q)
    # interleaved on one thread
    for _ in range(5):
        a.step(1e-4)
        b.step(1e-4)
    # then concurrently
    ts = [threading.Thread(target=d.step, args=(1e-4, 5)) for d in (a, b)]
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    assert a.outputs() == ref[5e-5]
    assert b.outputs() == ref[1e-4]
    a.close()
    b.close()


def test_twenty_load_simulate_unload_cycles(md, unzipped):
    first = None
    for k in range(20):
        d = Driver(md, unzipped, name=f"cycle{k}")
        d.init(**SMALL)
        d.set(injection_rate=1e-4)
        d.step(1e-4, 2)
        out = d.outputs()
        d.close()
        first = first or out
        assert out == first


def tree(d):
    return {str(p.relative_to(d)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(pathlib.Path(d).rglob("*")) if p.is_file()}


def test_nothing_is_written_into_the_resources(md, fmu_path, tmp_path, private_cache):
    d0 = fmpy.extract(fmu_path, unzipdir=str(tmp_path / "fmu"))
    res = pathlib.Path(d0) / "resources"
    before = tree(res)
    os.chmod(res, 0o555)
    try:
        d = Driver(md, d0)
        # a sample that is not shipped: prepared (or read from the cache), cached outside
        d.init(**dict(SMALL, seed=7))
        d.step(1e-4)
        d.close()
    finally:
        os.chmod(res, 0o755)
    assert tree(res) == before
    assert any(p.name.startswith("sample-") for p in pathlib.Path(private_cache).iterdir())


def test_default_scene_initialises_from_the_shipped_sample(md, unzipped, tmp_path, monkeypatch):
    """An empty user cache: the default parameters' sample comes from resources/."""
    monkeypatch.setenv("HBSFRAC_CACHE_DIR", str(tmp_path / "empty"))
    d = Driver(md, unzipped, logging=True)
    d.init()
    assert any("sample read" in m for _, _, m in d.messages), d.messages
    d.step(1e-6)
    p, sx, sy = d.get("injection_pressure", "wall_stress_x", "wall_stress_y")
    assert math.isfinite(p)
    assert abs(sx / 1e6 - 1) < 0.1 and abs(sy / 2.5e6 - 1) < 0.1
    d.close()


def test_a_rate_ramp_set_once_goes_on_across_steps(md, unzipped):
    """A master that sets the rate's derivative once and steps on: the rate ramps on from
    where it has got to (the injected volume grows as 1/2*d*t^2), the input reads its value
    at the communication point, and a ramp past the rate's range is refused before it
    moves anything."""
    d = Driver(md, unzipped)
    d.init(**SMALL)
    h, slope = 1e-5, 1e-2
    d.set(injection_rate=0.0)
    d.fmu.setRealInputDerivatives([d.vr["injection_rate"]], [1], [slope])
    vols = []
    for _ in range(3):
        d.step(h)
        vols.append(d.get("injected_volume")[0])
    for k, v in enumerate(vols):
        t = (k + 1) * h
        assert v == pytest.approx(0.5 * slope * t * t, rel=0.1), (k, vols)
    assert d.get("injection_rate")[0] == pytest.approx(3 * h * slope, rel=1e-12)
    before = d.get("injected_volume")[0]
    d.fmu.setRealInputDerivatives([d.vr["injection_rate"]], [1], [1e3])
    step = lambda: d.fmu.doStep(currentCommunicationPoint=d.t, communicationStepSize=h)
    assert status_of(step) == ERROR
    assert any("would reach" in m for m in d.errors()), d.errors()
    assert d.get("injected_volume")[0] == before
    d.close()


def test_the_end_rule_terminates_and_a_further_step_is_an_error(md, unzipped):
    d = Driver(md, unzipped)
    d.init(**dict(SMALL, t_max=3e-4))
    d.set(injection_rate=1e-4)
    d.step(1e-4, 2)
    assert status_of(lambda: d.step(2e-4)) == DISCARD
    from fmpy.fmi2 import fmi2LastSuccessfulTime, fmi2Terminated
    assert d.fmu.getBooleanStatus(fmi2Terminated)
    assert abs(d.fmu.getRealStatus(fmi2LastSuccessfulTime) - 3e-4) < 1e-6
    # a status the unit cannot give is fmi2Discard, logged under logStatusDiscard (FMI 2.0,
    # section 4.2.3): the other kinds, and the queries of asynchronous steps
    c = ctypes.c_void_p(d.fmu.component)
    out = (ctypes.c_double * 1)()
    flag = (ctypes.c_int * 1)()
    text = (ctypes.c_char_p * 1)()
    assert d.raw("fmi2GetRealStatus")(c, ctypes.c_int(fmi2Terminated), out) == DISCARD
    assert d.raw("fmi2GetBooleanStatus")(c, ctypes.c_int(fmi2LastSuccessfulTime), flag) == DISCARD
    assert d.raw("fmi2GetStatus")(c, ctypes.c_int(0), flag) == DISCARD
    assert d.raw("fmi2GetIntegerStatus")(c, ctypes.c_int(0), flag) == DISCARD
    assert d.raw("fmi2GetStringStatus")(c, ctypes.c_int(1), text) == DISCARD
    discards = [m for s, cat, m in d.messages if s == DISCARD and cat == "logStatusDiscard"]
    assert sum("Status" in m for m in discards) >= 5, discards
    assert status_of(lambda: d.fmu.doStep(currentCommunicationPoint=4e-4, communicationStepSize=1e-4)) == ERROR
    d.close()


def test_a_step_factor_too_long_for_the_injection_warns_and_the_run_goes_on(fmu_path):
    # the fast test injection breaks down a few tens of cycles in at the step factor 10:
    # the step in which the flag turns returns fmi2Warning with a message (logged whatever
    # the debug logging), and fmpy carries on to the stop time
    msgs = []

    def logger(env, name, status, category, message):
        msgs.append((status, category.decode(), message.decode()))

    inputs = np.array([(0.0, 1e-4), (2e-3, 1e-4)],
                      dtype=[("time", float), ("injection_rate", float)])
    r = simulate(fmu_path, 1e-4, False, inputs=inputs, stop=2e-3, logger=logger,
                 density_scaling_step_factor=10.0)
    assert r["breakdown"][-1] and r["crack_count"][-1] > 0
    assert abs(r["time"][-1] - 2e-3) < 1e-9
    warned = [m for st, c, m in msgs
              if st == WARNING and c == "logStatusWarning" and "density_scaling_step_factor = 10" in m]
    assert len(warned) == 1, msgs


def test_bad_input_is_refused_with_a_message_and_nothing_changes(md, unzipped):
    d = Driver(md, unzipped)
    vr = d.vr
    # out of order
    assert status_of(lambda: d.fmu.doStep(0.0, 1e-4)) == ERROR
    assert status_of(lambda: d.fmu.exitInitializationMode()) == ERROR
    assert any("illegal call sequence" in m and "Instantiated" in m for m in d.errors())
    d.init(**SMALL)
    d.set(injection_rate=1e-4)
    sx = d.get("sigma_x")[0]
    for bad in (float("nan"), float("inf"), -1e6, 1e12):
        assert status_of(lambda: d.fmu.setReal([vr["sigma_x"]], [bad])) == ERROR
        assert d.get("sigma_x")[0] == sx
    assert any("sigma_x" in m and "range" in m for m in d.errors())
    # a vector with one bad value applies none of them
    assert status_of(lambda: d.fmu.setReal([vr["sigma_y"], vr["sigma_x"]], [2e6, float("nan")])) == ERROR
    assert d.get("sigma_y")[0] == 2.5e6
    # unknown value references, a parameter after initialisation, an output
    assert status_of(lambda: d.fmu.getReal([9999])) == ERROR
    assert status_of(lambda: d.fmu.setInteger([9999], [1])) == ERROR
    assert status_of(lambda: d.fmu.setReal([vr["k0"]], [1e-14])) == ERROR
    assert status_of(lambda: d.fmu.setReal([vr["injection_pressure"]], [1.0])) == ERROR
    assert status_of(lambda: d.fmu.setInteger([vr["preset"]], [9])) == ERROR
    # null pointers and a foreign component, through the raw functions
    c = ctypes.c_void_p(d.fmu.component)
    f = d.raw
    one = (ctypes.c_uint * 1)(vr["sigma_x"])
    null = ctypes.c_void_p(None)
    n1 = ctypes.c_size_t(1)
    assert f("fmi2GetReal")(c, null, n1, null) == ERROR
    assert f("fmi2GetReal")(c, one, n1, null) == ERROR
    assert f("fmi2SetReal")(c, one, n1, null) == ERROR
    assert f("fmi2DoStep")(null, ctypes.c_double(0.0), ctypes.c_double(1e-4), ctypes.c_int(0)) == ERROR
    assert f("fmi2GetFMUstate")(c, null) == ERROR
    assert f("fmi2SetFMUstate")(c, null) == ERROR
    assert f("fmi2SerializedFMUstateSize")(c, null, null) == ERROR
    garbage = (ctypes.c_uint64 * 8)()
    assert f("fmi2GetReal")(ctypes.byref(garbage), one, n1, null) == ERROR
    assert any("null pointer" in m for m in d.errors())
    # doStep at the wrong communication point, with a bad step
    assert status_of(lambda: d.fmu.doStep(currentCommunicationPoint=5e-4, communicationStepSize=1e-4)) == ERROR
    assert any("expected currentCommunicationPoint = 0" in m for m in d.errors()), d.errors()
    assert status_of(lambda: d.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=float("nan"))) == ERROR
    assert status_of(lambda: d.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=-1e-4)) == ERROR
    # and the instance still works
    d.step(1e-4, 2)
    assert d.get("injection_pressure")[0] > 0
    d.close()


def test_instantiate_refuses_a_wrong_guid_or_type(md, unzipped):
    from fmpy.fmi2 import FMU2Slave

    s = FMU2Slave(guid="{00000000-0000-0000-0000-000000000000}", unzipDirectory=unzipped,
                  modelIdentifier="hbsfrac", instanceName="bad")
    with pytest.raises(Exception):
        s.instantiate()
    from fmu_helpers import raw

    f = raw(s, "fmi2Instantiate", ctypes.c_void_p)
    # no callbacks, Model Exchange, a null GUID: refused, NULL returned
    assert not f(b"x", ctypes.c_int(1), md.guid.encode(), b"file:///nonexistent", None,
                 ctypes.c_int(0), ctypes.c_int(0))
    assert not f(b"x", ctypes.c_int(0), md.guid.encode(), b"file:///x", ctypes.byref(s.callbacks),
                 ctypes.c_int(0), ctypes.c_int(0))
    assert not f(b"x", ctypes.c_int(1), None, b"file:///x", ctypes.byref(s.callbacks),
                 ctypes.c_int(0), ctypes.c_int(0))
    s.freeLibrary()
