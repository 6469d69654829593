"""Signals on request, sweeps on threads and on a Dask cluster, the CLI's
sweep with resume, and the columnar result's pandas and Parquet exits."""

from __future__ import annotations

import csv
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_array_equal

import hafc

ROOT = Path(__file__).resolve().parents[3]

# two grid plants x one draw, two schemes, a handful of executions: each
# plant runs its own friction identification, so keep the family small and
# the identification's sweep short (8 speeds per direction over 20 rad)
QUICK_ID = {"identify": {"slowest": 0.5, "per_direction": 8, "distance": 20.0}}
TB = hafc.Testbed().updated(QUICK_ID)
VARY = {"drive.j_l": [1.0, 1.5], "friction.load.fc": ("uniform", 0.7, 1.0)}
SMALL = dict(testbed=TB, vary=VARY, samples=1, schemes=["FF-C", "FF-A"], executions=3, seeds=[1, 2])


def test_signals_on_request_keep_the_metrics_complete() -> None:
    full = hafc.simulate(scheme="FF-A", executions=2)
    some = hafc.simulate(scheme="FF-A", executions=2, signals=["plant.theta_l", "compensator.u"], every=10)
    none = hafc.simulate(scheme="FF-A", executions=2, signals=None)
    n = len(full["signals"]["t"])
    assert sorted(some["signals"]) == ["compensator.u", "plant.theta_l", "t"]
    assert len(some["signals"]["t"]) == (n + 9) // 10
    assert_array_equal(some["signals"]["compensator.u"], full["signals"]["compensator.u"][::10])
    assert none["signals"] == {}
    for k, v in full["executions"].items():
        assert_array_equal(none["executions"][k], v)
        assert_array_equal(some["executions"][k], v)
    # a group keeps every field below it, arrays whole
    g = hafc.simulate(scheme="FF-A", executions=1, signals=["plant.z"])
    assert g["signals"]["plant.z"].shape == (n // 2, 3)


def test_signal_errors_name_the_argument() -> None:
    with pytest.raises(hafc.HafcError, match=r"signals: unknown signal `plant\.thetaL`; known: t, "):
        hafc.simulate(executions=1, signals=["plant.thetaL"])
    with pytest.raises(hafc.HafcError, match=r"signals: `plant\.z\[0\]`: name the field"):
        hafc.simulate(executions=1, signals=["plant.z[0]"])
    with pytest.raises(hafc.HafcError, match='signals: expected "all"'):
        hafc.simulate(executions=1, signals="everything")
    with pytest.raises(hafc.HafcError, match="every: must be at least 1"):
        hafc.simulate(executions=1, every=0)


def test_sweep_rows_are_plant_by_scheme_by_seed() -> None:
    r = hafc.sweep(**SMALL)
    assert len(r) == 2 * 2 * 2
    assert r.keys_varied == ["drive.j_l", "friction.load.fc"]
    assert r.plants.shape == (2, 2)
    assert set(r["scheme"]) == {"FF-C", "FF-A"}
    assert_array_equal(r["drive.j_l"][r["plant"] == 1], 1.5)
    # one draw, shared by both grid points
    assert len(set(r["friction.load.fc"])) == 1
    assert 0.7 <= r["friction.load.fc"][0] < 1.0
    assert np.all(r["error"] == "")
    # FF-A removes most of No-Comp's motor error on every plant
    ffa = r["scheme"] == "FF-A"
    assert np.all(r["motor_2norm_improvement_percent"][ffa] > 50.0)
    # a sweep's row equals simulate on the same plant
    tb = TB.updated({"drive": {"j_l": 1.5}, "friction": {"load": {"fc": float(r["friction.load.fc"][0])}}})
    one = hafc.simulate(tb, scheme="FF-A", executions=3, seed=2, signals=None)
    row = (r["plant"] == 1) & ffa & (r["seed"] == 2)
    assert r["load_2norm"][row][0] == one["executions"]["load_2norm"][-1]


def test_sweep_draws_are_seeded_and_errors_name_the_key() -> None:
    kw = dict(testbed=TB, vary={"drive.d_j": ("lognormal", 2.0, 0.2)}, samples=3, schemes=["No-Comp"], executions=1)
    a, b = hafc.sweep(**kw), hafc.sweep(**kw)  # type: ignore[arg-type]
    assert_array_equal(a["drive.d_j"], b["drive.d_j"])
    assert len(set(a["drive.d_j"])) == 3
    with pytest.raises(hafc.HafcError, match=r'vary\."drive\.jl": unknown testbed key'):
        hafc.sweep(vary={"drive.jl": [1.0]})
    with pytest.raises(hafc.HafcError, match="samples: required"):
        hafc.sweep(vary={"drive.j_l": ("normal", 1.0, 0.1)})
    with pytest.raises(hafc.HafcError, match=r'vary\."drive\.j_l": expected \("uniform", lo, hi\)'):
        hafc.sweep(vary={"drive.j_l": ("beta", 1.0, 2.0)}, samples=2)
    with pytest.raises(hafc.HafcError, match=r"plant \(friction\.load\.fc = -1\): friction\.load\.fc: must be positive"):
        hafc.sweep(vary={"friction.load.fc": [-1.0]})
    with pytest.raises(hafc.HafcError, match="schemes: unknown scheme"):
        hafc.sweep(schemes=["FF-Z"])


def test_sweep_on_a_dask_cluster_equals_the_local_run() -> None:
    distributed = pytest.importorskip(
        "dask.distributed", reason="needs dask[distributed]: pip install 'hafc[sweep]'")
    local = hafc.sweep(**SMALL)
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster, distributed.Client(cluster) as client:
        remote = hafc.sweep(**SMALL, executor=client.get_executor())
        workers = client.run(os.getpid)
    assert len(workers) == 2
    assert local.keys() == remote.keys()
    for k in local:
        assert_array_equal(local[k], remote[k], err_msg=k)


def test_sweep_result_to_pandas_and_parquet(tmp_path: Path) -> None:
    pd = pytest.importorskip("pandas", reason="needs pandas: pip install 'hafc[sweep]'")
    pytest.importorskip("pyarrow", reason="needs pyarrow: pip install 'hafc[sweep]'")
    r = hafc.sweep(testbed=TB, vary={"drive.j_l": [1.2]}, schemes=["No-Comp", "FF-C"], executions=1)
    df = r.to_pandas()
    assert list(df.columns) == r.columns and len(df) == 2
    assert np.isnan(df["load_2norm_improvement_percent"][0])
    path = tmp_path / "sweep.parquet"
    r.to_parquet(path)
    back = pd.read_parquet(path)
    assert_array_equal(back["load_2norm"].to_numpy(), r["load_2norm"])
    assert [p.name for p in tmp_path.iterdir()] == ["sweep.parquet"]


def test_cli_sweep_resumes_and_equals_python(tmp_path: Path) -> None:
    exe = os.environ.get("HAFC_CLI")
    cmd = [exe] if exe else ["cargo", "run", "-q", "--release", "-p", "hafc-sim", "--"]
    spec = tmp_path / "spec.toml"
    spec.write_text(
        'schemes = ["FF-C", "FF-A"]\nexecutions = 3\nseeds = [1, 2]\nsamples = 1\n'
        '[testbed.identify]\nslowest = 0.5\nper_direction = 8\ndistance = 20.0\n'
        '[vary]\n"drive.j_l" = [1.0, 1.5]\n"friction.load.fc" = { uniform = [0.7, 1.0] }\n'
    )
    out = tmp_path / "out"
    run = lambda: subprocess.run(  # noqa: E731
        cmd + ["sweep", str(spec), "--out", str(out), "--jobs", "2"],
        check=True, cwd=ROOT, capture_output=True, text=True,
    )
    first = run()
    assert "0 resumed" in first.stdout
    # drop one finished run: the rerun does that one task only
    runs = sorted((out / "runs").iterdir())
    assert len(runs) == 4
    runs[1].unlink()
    second = run()
    assert "1 tasks run now, 3 resumed" in second.stdout
    rows = list(csv.DictReader((out / "sweep.csv").open()))
    py = hafc.sweep(**SMALL)
    assert [r["scheme"] for r in rows] == list(py["scheme"])
    for name in ["load_2norm", "motor_infnorm", "drive.j_l", "friction.load.fc"]:
        assert_array_equal([float(r[name]) for r in rows], py[name], err_msg=name)
    # a different spec in the same directory is refused
    spec.write_text(spec.read_text().replace("executions = 3", "executions = 4"))
    bad = subprocess.run(cmd + ["sweep", str(spec), "--out", str(out)], cwd=ROOT, capture_output=True, text=True)
    assert bad.returncode != 0 and "holds a different sweep" in bad.stderr
