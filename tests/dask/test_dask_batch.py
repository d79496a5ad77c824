"""tofly.dask and ``tofly batch`` on a real ``dask.distributed.LocalCluster`` (2 worker processes on
127.0.0.1): bit-for-bit equality with ``steer_many``, per-row statuses, the output schema, resume
after an interrupted run, a worker killed mid-run, and one-line errors for bad input."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import tofly

dd = pytest.importorskip("dask.dataframe")
da = pytest.importorskip("dask.array")
distributed = pytest.importorskip("distributed")
pa = pytest.importorskip("pyarrow")
pq = pytest.importorskip("pyarrow.parquet")
pd = pytest.importorskip("pandas")

import tofly.dask as td  # noqa: E402
from tofly.cli import main  # noqa: E402
from tofly.cli.batch import MANIFEST  # noqa: E402

G = (0.0, 0.0, -9.8)


@pytest.fixture(scope="module")
def client():
    with distributed.LocalCluster(n_workers=2, processes=True, host="127.0.0.1", threads_per_worker=1,
                                  dashboard_address=":0", silence_logs=40,
                                  env={"RAYON_NUM_THREADS": "1"}) as cluster, \
            distributed.Client(cluster) as c:
        yield c


def _problems(n: int, seed: int = 0) -> np.ndarray:
    """(n, 12) problems; row 3 has a NaN (INVALID_INPUT), row 5 an unreachable climb at its accel_max."""
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(n, 12)) * 5
    x[3, 0] = np.nan
    return x


def _accel(n: int) -> np.ndarray:
    a = np.full(n, 10.5)
    a[5] = 5.0  # below |g|: a goal 50 m up cannot be reached
    return a


def _infeasible(x: np.ndarray) -> np.ndarray:
    x = x.copy()
    x[5, :6] = 0.0
    x[5, 6:] = [0.0, 0.0, 50.0, 0.0, 0.0, 0.0]
    return x


def _reference(x: np.ndarray, accel) -> tofly.BatchStatus:
    return tofly.steer_many(x[:, 0:3], x[:, 3:6], x[:, 6:9], x[:, 9:12], accel_max=accel, gravity=G)


def _frame(x: np.ndarray, accel=None) -> pd.DataFrame:
    df = pd.DataFrame(x, columns=list(td.INPUT_COLUMNS))
    if accel is not None:
        df["accel_max"] = accel
    df.insert(0, "id", np.arange(len(x), dtype=np.int64) * 10)
    return df


def _same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    return a.dtype == b.dtype and np.array_equal(np.ascontiguousarray(a).view(np.uint8),
                                                 np.ascontiguousarray(b).view(np.uint8))


def test_steer_many_on_dask_arrays_is_bit_for_bit(client):
    n = 20_000
    x = _infeasible(_problems(n))
    acc = _accel(n)
    ref = _reference(x, acc)
    arrays = [da.from_array(x[:, 3 * k: 3 * k + 3], chunks=(3_000, 3)) for k in range(4)]
    result = td.steer_many(*arrays, accel_max=da.from_array(acc, chunks=3_000), gravity=G)
    duration, status = client.compute([result.duration, result.status], sync=True)
    assert _same_bits(duration, ref.duration) and _same_bits(status, ref.status)
    assert status[3] == tofly.BatchStatus.INVALID_INPUT and status[5] == tofly.BatchStatus.INFEASIBLE
    # A scalar accel_max and numpy inputs (one block).
    ref2 = _reference(x, 10.5)
    d2, s2 = td.steer_many(x[:, 0:3], x[:, 3:6], x[:, 6:9], x[:, 9:12], accel_max=10.5, gravity=G).compute()
    assert _same_bits(d2, ref2.duration) and _same_bits(s2, ref2.status)
    with pytest.raises(tofly.InvalidInputError):
        td.steer_many(x[:, 0:2], x[:, 3:6], x[:, 6:9], x[:, 9:12], accel_max=10.5)


def test_steer_frame_is_bit_for_bit_with_costates(client):
    n = 5_000
    x = _infeasible(_problems(n, seed=1))
    acc = _accel(n)
    ref = _reference(x, acc)
    out = client.compute(td.steer_frame(dd.from_pandas(_frame(x, acc), npartitions=4), gravity=G,
                                        costates=True), sync=True)
    assert list(out.columns) == ["id", *td.OUTPUT_COLUMNS, *td.COSTATE_COLUMNS]
    assert _same_bits(out["duration"].to_numpy(), ref.duration)
    assert _same_bits(out["status"].to_numpy(), ref.status)
    assert (out["id"].to_numpy() == np.arange(n) * 10).all()
    assert out["message"][3] == ref.message(3) and pd.isna(out["message"][0])
    eta, xi = ref.segment(7).navigation_vectors
    assert _same_bits(out.loc[7, ["eta_x", "eta_y", "eta_z"]].to_numpy(np.float64), eta)
    assert _same_bits(out.loc[7, ["xi_x", "xi_y", "xi_z"]].to_numpy(np.float64), xi)
    assert np.isnan(out.loc[5, "eta_x"])
    with pytest.raises(tofly.InvalidInputError, match="p1y"):
        td.steer_frame(dd.from_pandas(_frame(x).drop(columns="p1y"), npartitions=1), accel_max=10.5)
    with pytest.raises(tofly.InvalidInputError, match="no accel_max"):
        td.solve_frame(_frame(x))


def test_plan_many_maps_plan_over_a_bag(client):
    lists = [[[0, 0, 0], [5, 0, 1], [5, 5, 0]], [[0, 0, 0], [3, 4, 0], [6, 0, 2], [9, 4, 0]],
             [[0, 0, 0], [0, 0, 0]]]
    got = client.compute(td.plan_many(lists, accel_max=10.5, gravity=G, errors="return"), sync=True)
    for wp, res in zip(lists[:2], got[:2], strict=True):
        traj = tofly.plan(wp, accel_max=10.5, gravity=G)
        assert res["duration"] == traj.duration
        assert _same_bits(res["segment_durations"], np.asarray(traj.segment_durations, dtype=np.float64))
    assert isinstance(got[2], tofly.InvalidInputError)
    with pytest.raises(tofly.InvalidInputError):
        client.compute(td.plan_many(lists, accel_max=10.5, gravity=G), sync=True)


def _run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    cap = capsys.readouterr()
    return code, cap.out, cap.err


def _read_results(out: Path) -> pd.DataFrame:
    return pd.read_parquet(out)


def test_batch_cli_schema_and_values(client, tmp_path, capsys):
    n = 30_000
    x = _infeasible(_problems(n, seed=2))
    acc = _accel(n)
    ref = _reference(x, acc)
    src = tmp_path / "problems.csv"
    _frame(x, acc).to_csv(src, index=False)
    out = tmp_path / "results"
    code, stdout, err = _run(capsys, "batch", str(src), "--out", str(out), "--blocksize", "500KB",
                             "--costates", "--scheduler", client.scheduler.address)
    assert code == 0, err
    parts = sorted(out.glob("part-*.parquet"))
    assert len(parts) > 2 and (out / MANIFEST).exists()
    assert f"{n} rows" in stdout and "INFEASIBLE 1" in stdout and "INVALID_INPUT 1" in stdout
    schema = pq.read_schema(parts[0])
    assert schema.names == ["id", "duration", "status", "message", *td.COSTATE_COLUMNS]
    assert schema.field("duration").type == pa.float64() and schema.field("status").type == pa.uint8()
    assert pa.types.is_string(schema.field("message").type) or pa.types.is_large_string(
        schema.field("message").type)
    res = _read_results(out)
    # CSV round-trips floats exactly (shortest repr), so the values are steer_many's bit for bit.
    assert (res["id"].to_numpy() == np.arange(n) * 10).all()
    assert _same_bits(res["duration"].to_numpy(), ref.duration)
    assert _same_bits(res["status"].to_numpy(), ref.status)
    assert res["message"][5] == ref.message(5) and res["message"].isna().sum() == n - 2


def test_batch_resumes_after_an_interrupted_run(client, tmp_path, capsys):
    n = 20_000
    x = _problems(n, seed=3)
    src = tmp_path / "problems.parquet"
    _frame(x).to_parquet(src, row_group_size=4_000)
    out = tmp_path / "results"
    args = ("batch", str(src), "--out", str(out), "--accel-max", "10.5", "--gravity", *map(str, G),
            "--scheduler", client.scheduler.address, "--quiet")
    assert _run(capsys, *args)[0] == 0
    parts = sorted(out.glob("part-*.parquet"))
    assert len(parts) == 5
    full = _read_results(out)
    # An interrupted run: two parts never renamed into place, one staging file left half written.
    kept = {p: p.stat().st_mtime_ns for p in parts[:3]}
    for p in parts[3:]:
        p.unlink()
    (out / f".{parts[3].name}.dead.tmp").write_bytes(b"PAR1 half")
    code, stdout, _ = _run(capsys, *args)
    assert code == 0 and "(3 already written)" in stdout and "8000 rows in 2 partitions" in stdout
    assert {p: p.stat().st_mtime_ns for p in parts[:3]} == kept
    again = _read_results(out)
    assert len(again) == n
    assert _same_bits(again["duration"].to_numpy(), full["duration"].to_numpy())
    assert _same_bits(again["duration"].to_numpy(), _reference(x, 10.5).duration)
    # Another run into the same directory is refused rather than mixed in.
    code, _, err = _run(capsys, "batch", str(src), "--out", str(out), "--accel-max", "9",
                        "--scheduler", client.scheduler.address)
    assert code == 2 and err.count("\n") == 1 and "another run" in err


def test_batch_loses_no_row_when_a_worker_is_killed(client, tmp_path, capsys):
    n = 120_000
    x = _problems(n, seed=4)
    src = tmp_path / "problems.parquet"
    _frame(x).to_parquet(src, row_group_size=4_000)  # 30 partitions
    out = tmp_path / "results"
    pids = client.run(os.getpid)
    codes: list[int] = []
    worker = threading.Thread(target=lambda: codes.append(main(
        ["batch", str(src), "--out", str(out), "--accel-max", "10.5", "--gravity", *map(str, G),
         "--scheduler", client.scheduler.address, "--quiet"])))
    worker.start()
    deadline = time.monotonic() + 30
    while not list(out.glob("part-*.parquet")) and time.monotonic() < deadline:
        time.sleep(0.01)
    victim = next(iter(pids.values()))
    os.kill(victim, signal.SIGKILL)
    worker.join(timeout=120)
    assert codes == [0]
    res = _read_results(out)
    assert len(res) == n and (res["id"].to_numpy() == np.arange(n) * 10).all()
    assert _same_bits(res["duration"].to_numpy(), _reference(x, 10.5).duration)
    client.wait_for_workers(2, timeout=60)  # the nanny restarts the killed worker
    assert victim not in client.run(os.getpid).values()


def test_batch_on_the_default_local_cluster(tmp_path, capsys):
    x = _problems(2_000, seed=5)
    src = tmp_path / "p.csv"
    _frame(x).to_csv(src, index=False)
    code, stdout, err = _run(capsys, "batch", str(src), "--out", str(tmp_path / "r"), "--workers", "2",
                             "--gravity", *map(str, G))
    assert code == 0, err
    assert "2000 rows" in stdout and "partitions" in err  # the progress line
    res = _read_results(tmp_path / "r")
    ref = _reference(x, tofly.defaults.PAPER_DRONE.accel_max)
    assert _same_bits(res["duration"].to_numpy(), ref.duration)


@pytest.mark.parametrize(
    "case, needle",
    [("missing", "lack the column(s) v1z"), ("text", "v0x (string) are not numeric"),
     ("scheduler", "cannot reach the Dask scheduler"), ("suffix", "give a .csv or .parquet"),
     ("nofile", "no such file")],
)
def test_batch_bad_input_exits_2_with_one_line(tmp_path, capsys, case, needle):
    x = _problems(10)
    df = _frame(x)
    src = tmp_path / "p.csv"
    extra: list[str] = []
    if case == "missing":
        df = df.drop(columns="v1z")
    elif case == "text":
        df["v0x"] = "fast"
    elif case == "scheduler":
        extra = ["--scheduler", "tcp://127.0.0.1:9"]
    elif case == "suffix":
        src = tmp_path / "p.txt"
    df.to_csv(src, index=False)
    if case == "nofile":
        src = tmp_path / "absent.csv"
    code, _, err = _run(capsys, "batch", str(src), "--out", str(tmp_path / "r"), *extra)
    assert code == 2 and err.count("\n") == 1 and err.startswith("tofly: error:"), err
    assert needle in err, err
    assert not list((tmp_path / "r").glob("part-*")) if (tmp_path / "r").exists() else True


def test_import_tofly_loads_neither_dask_nor_tofly_dask():
    code = ("import sys, tofly, tofly.cli\n"
            "bad = sorted(m for m in sys.modules if m.split('.')[0] in ('dask', 'distributed', 'pyarrow')"
            " or m == 'tofly.dask')\n"
            "assert not bad, bad\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr


def test_batch_bad_value_deep_in_a_csv_exits_2_with_one_line(client, tmp_path, capsys):
    x = _problems(30_000, seed=6)
    df = _frame(x).astype({"v0y": object})
    df.loc[len(df) - 5, "v0y"] = "oops"  # past the rows Dask samples for the types
    src = tmp_path / "p.csv"
    df.to_csv(src, index=False)
    code, _, err = _run(capsys, "batch", str(src), "--out", str(tmp_path / "r"), "--blocksize", "500KB",
                        "--accel-max", "10.5", "--scheduler", client.scheduler.address, "--quiet")
    assert code == 2 and err.count("\n") == 1 and err.startswith("tofly: error: partition "), err
    assert "oops" in err
