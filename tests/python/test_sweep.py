"""examples/sweep.py on a LocalCluster with 2 workers: every task's summary is gathered, and
a failing task is reported with its error, not dropped (issue 6)."""
import pathlib
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "examples"))
import sweep  # noqa: E402


@pytest.fixture(scope="module")
def client():
    from distributed import Client, LocalCluster

    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None)
    c = Client(cluster)
    yield c
    c.close()
    cluster.close()


def test_sweep_gathers_every_task_and_reports_failures(client, fmu_path):
    assert len(client.scheduler_info()["workers"]) == 2
    # hydrate_saturation = 1.5 is out of range: those tasks fail at initialisation
    params = {"hydrate_saturation": [0.0, 1.5], "injection_rate": [1e-4, 2e-4]}
    rows = sweep.run_study(client, fmu_path, params, [0, 1], dict(sweep.SMALL), stop=6e-4, step=2e-4)
    assert len(rows) == 8 and [r["task"] for r in rows] == list(range(8))
    ok = [r for r in rows if r["status"] == "ok"]
    bad = [r for r in rows if r["status"] != "ok"]
    assert len(ok) == 4 and len(bad) == 4
    for r in ok:
        assert r["hydrate_saturation"] == 0.0
        assert all(k in r for k in sweep.RESULTS)
        assert abs(r["time_s"] - 6e-4) < 1e-9 and r["injection_pressure"] > 0
        # the rate input reached the unit: the injected volume is rate x time
        assert abs(r["injected_volume"] / (r["injection_rate"] * 6e-4) - 1) < 1e-2
    for r in bad:
        assert r["hydrate_saturation"] == 1.5
        assert "hydrate_saturation" in r["error"] and "range" in r["error"], r["error"]
    # the same setting and seed give the same numbers, on whichever worker they ran
    again = sweep.run_study(client, fmu_path, {"injection_rate": [2e-4]}, [1], dict(sweep.SMALL),
                            stop=6e-4, step=2e-4)
    first = next(r for r in ok if r["injection_rate"] == 2e-4 and r["seed"] == 1)
    assert again[0]["injection_pressure"] == first["injection_pressure"]
    table = sweep.aggregate(rows, list(params))
    assert len(table) == 4
    for t in table:
        assert t["tasks"] == 2
        assert t["failed"] == (2 if t["hydrate_saturation"] == 1.5 else 0)
        if t["failed"] == 0:
            # the table's means are those of its point's two tasks
            mine = [r for r in ok if r["injection_rate"] == t["injection_rate"]]
            assert len(mine) == 2
            for key in ("crack_count", "fracture_extent", "wall_time_s"):
                xs = [float(r[key]) for r in mine]
                mean = sum(xs) / 2
                assert abs(t[key + "_mean"] - mean) <= 1e-12 * max(abs(mean), 1.0), key
                # the sample standard deviation of two: |a - b| / sqrt(2)
                sd = abs(xs[0] - xs[1]) / 2 ** 0.5
                assert abs(t[key + "_spread"] - sd) <= 1e-12 * max(sd, 1.0), key
            assert t["wall_time_s_mean"] > 0
