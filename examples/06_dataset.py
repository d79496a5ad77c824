"""A seeded dataset of random two-point problems for the paper's drone, solved on a local Dask cluster
with tofly.dask, written to Parquet, summarised, with a histogram of the minimum times.

Needs the dask extra: pip install 'tofly[dask]'. Check: the Dask result equals one steer_many call bit
for bit, and every solved time respects the bound of the largest possible acceleration
(|Δp| ≤ |v0| T + (a + |g|) T² / 2, whatever the thrust does: an independent lower bound).
"""

import tempfile
from pathlib import Path

import dask
import dask.dataframe as dd
import numpy as np
import pandas as pd
import tofly
import tofly.dask as td
from distributed import Client, LocalCluster
from tofly.defaults import PAPER_DRONE

N = 200_000
SEED = 6
A, G = PAPER_DRONE.accel_max, PAPER_DRONE.gravity

PARTS = 8


def make_part(i: int) -> pd.DataFrame:
    """Partition i of the dataset, from its own seed: the same rows on any worker, in any order."""
    rng = np.random.default_rng([SEED, i])
    n = N // PARTS
    return pd.DataFrame(
        np.hstack([
            rng.uniform(-20, 20, (n, 3)),  # p0, m
            rng.uniform(-3, 3, (n, 3)),  # v0, m/s
            rng.uniform(-20, 20, (n, 3)),  # p1, m
            rng.uniform(-3, 3, (n, 3)),  # v1, m/s
        ]),
        columns=list(td.INPUT_COLUMNS),
    )


with tempfile.TemporaryDirectory() as tmp, dask.config.set({"temporary-directory": tmp}):
    # Threads are enough here: steer_many releases the GIL. A cluster: Client("tcp://host:8786").
    with LocalCluster(n_workers=1, threads_per_worker=2, processes=False, dashboard_address=":0",
                      local_directory=tmp) as cluster, Client(cluster):
        problems_dd = dd.from_map(make_part, range(PARTS))
        results = td.steer_frame(problems_dd, accel_max=A, gravity=G)
        out = Path(tmp) / "results.parquet"
        results.to_parquet(str(out), write_index=False)
    table = pd.read_parquet(out)

problems = pd.concat([make_part(i) for i in range(PARTS)], ignore_index=True)
ref = tofly.steer_many(*(problems[list(td.INPUT_COLUMNS[3 * k: 3 * k + 3])].to_numpy() for k in range(4)),
                       accel_max=A, gravity=G)
assert np.array_equal(table["duration"].to_numpy(), ref.duration, equal_nan=True)
assert np.array_equal(table["status"].to_numpy(), ref.status)

solved = table["status"].to_numpy() == tofly.BatchStatus.SOLVED
T = table["duration"].to_numpy()[solved]
p0, p1 = problems[["p0x", "p0y", "p0z"]].to_numpy(), problems[["p1x", "p1y", "p1z"]].to_numpy()
dp = np.linalg.norm(p1 - p0, axis=1)
v0 = np.linalg.norm(problems[["v0x", "v0y", "v0z"]].to_numpy(), axis=1)
amax = A + np.linalg.norm(G)
bound = (-v0 + np.sqrt(v0**2 + 2 * amax * dp)) / amax  # root of |Δp| = |v0| T + amax T² / 2
assert (T >= bound[solved] * (1 - 1e-12)).all()  # 1e-12: rounding of the bound's own arithmetic

print(f"{N} problems (seed {SEED}), accel_max {A:g} m/s²: "
      + ", ".join(f"{s.name} {int((table['status'] == s).sum())}" for s in tofly.BatchStatus))
q = np.quantile(T, [0, 0.5, 0.99, 1])
print(f"minimum time: min {q[0]:.3f} s, median {q[1]:.3f} s, p99 {q[2]:.3f} s, max {q[3]:.3f} s")
counts, edges = np.histogram(T, bins=12)
for c, lo, hi in zip(counts, edges[:-1], edges[1:], strict=True):
    print(f"  {lo:5.2f}-{hi:5.2f} s {c:7d} {'#' * int(50 * c / counts.max())}")
