"""The portable FMU (scripts/fmu-portable, built by scripts/test): its library asks for no
glibc symbol newer than 2.17 and no shared library beyond the C runtime, it is linked
NODELETE, and fmpy simulates it to the same numbers as the native build."""
import os
import pathlib
import re
import subprocess
import zipfile

import fmpy
import numpy as np
import pytest

from conftest import ROOT, SMALL

PORTABLE = pathlib.Path(os.environ.get("HBSFRAC_PORTABLE_FMU",
                                       ROOT / "target" / "fmu" / "hbsfrac-portable.fmu"))
C_RUNTIME = {"libc.so.6", "ld-linux-x86-64.so.2", "libpthread.so.0", "libdl.so.2", "libm.so.6",
             "librt.so.1", "libgcc_s.so.1"}


@pytest.fixture(scope="module")
def portable(tmp_path_factory):
    assert PORTABLE.is_file(), f"{PORTABLE} is missing: run scripts/fmu-portable"
    d = tmp_path_factory.mktemp("portable")
    with zipfile.ZipFile(PORTABLE) as z:
        z.extract("binaries/linux64/hbsfrac.so", d)
    return d / "binaries" / "linux64" / "hbsfrac.so"


def test_glibc_2_17_and_c_runtime_only(portable):
    syms = subprocess.run(["objdump", "-T", str(portable)], capture_output=True, text=True,
                          check=True).stdout
    versions = {tuple(int(x) for x in v.split(".")) for v in re.findall(r"GLIBC_([0-9.]+)", syms)}
    assert versions, "no versioned glibc symbols found"
    assert max(versions) <= (2, 17), f"needs GLIBC_{'.'.join(map(str, max(versions)))}"
    dyn = subprocess.run(["readelf", "-d", str(portable)], capture_output=True, text=True,
                         check=True).stdout
    needed = set(re.findall(r"\(NEEDED\).*\[(.+)\]", dyn))
    assert needed <= C_RUNTIME, f"unexpected NEEDED libraries: {needed - C_RUNTIME}"
    assert "NODELETE" in dyn


def test_fmpy_simulates_the_portable_fmu_like_the_native_one(fmu_path):
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(PORTABLE)) == []
    inp = np.array([(0.0, 1e-4), (1.0, 1e-4)], dtype=[("time", float), ("injection_rate", float)])
    out = ["injection_pressure", "breakdown_pressure", "crack_count"]
    a = fmpy.simulate_fmu(str(PORTABLE), stop_time=2e-3, output_interval=2e-4, start_values=SMALL,
                          input=inp, output=out)
    b = fmpy.simulate_fmu(fmu_path, stop_time=2e-3, output_interval=2e-4, start_values=SMALL,
                          input=inp, output=out)
    for name in out:
        assert np.array_equal(a[name], b[name]), name
    assert a["injection_pressure"].max() > 1e6
