"""Dask throughput and overhead of tofly.dask (issue 19).

Each partition of ``--partition-rows`` random problems is generated from its own seed and solved by
``tofly.dask.solve_frame`` (one ``steer_many``); only the status counts come back. Three runs of the
same ``--rows`` problems:

- ``bare``: one process without Dask, partition after partition, Rust on one thread
  (``RAYON_NUM_THREADS=1``);
- ``dask 1``: a LocalCluster of one worker process, one thread, Rust on one thread;
- ``dask 2``: two worker processes, each as above (this machine has two cores).

Printed: wall time, rows/s, the speed-up of 2 workers over 1, the overhead of Dask over bare
(same work, same threads), and the peak resident memory of each worker process (ru_maxrss), which
bounds a run's memory whatever ``--rows`` is (partitions are generated, solved and dropped on the
worker). No assertion: a benchmark. Run::

    .venv/bin/python benches/bench_dask.py                 # 10^7 rows, 10^6 per partition
    .venv/bin/python benches/bench_dask.py --rows 2000000  # quicker
    .venv/bin/python benches/bench_dask.py --repeat 2      # best of two, interleaved (shared machines)

Measured 2026-12-23 on the shared 2-core development machine (other sessions were running), 10^7 rows
in 10 partitions of 10^6:

=========================  =============  ==============  ============  =====================
run                        wall, default  rows/s          --repeat 2    peak RSS per process
=========================  =============  ==============  ============  =====================
bare (1 process, 1 thread)  46.25 s       216,194         49.13 s       519 MB
dask, 1 worker process      51.37 s       194,651         50.63 s       543-548 MB
dask, 2 worker processes    26.78 s       373,465         46.74 s       538-553 MB
=========================  =============  ==============  ============  =====================

The first run: 2 workers 1.92x one worker (target 1.8x), Dask overhead +11.1 % over bare at 10^6
rows per partition (target 10 %); the second (--repeat 2, while other jobs held a core): +3.0 %, and
no speed-up, since the second core was busy. The peak memory of a worker is set by the partition
(~550 MB at 10^6 rows, input, output and the solver's arrays), not by the run: 538 MB at 2x10^6 rows,
548 MB at 10^7. Repeat on an idle machine before quoting the speed-up.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

import numpy as np

SEED = 19


def make_part(i: int, rows: int):  # noqa: ANN201
    import pandas as pd
    import tofly.dask as td

    rng = np.random.default_rng([SEED, i])
    x = rng.normal(size=(rows, 12)) * 5.0
    return pd.DataFrame(x, columns=list(td.INPUT_COLUMNS))


def solve_part(i: int, rows: int) -> list[int]:
    import tofly.dask as td

    out = td.solve_frame(make_part(i, rows), accel_max=10.5, gravity=(0.0, 0.0, -9.8))
    return np.bincount(out["status"].to_numpy(), minlength=4).tolist()


def peak_rss_mb() -> float:
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def bare(parts: int, rows: int) -> dict:
    """In a fresh process with RAYON_NUM_THREADS=1 (the pool is sized when Rust first runs)."""
    here = os.path.dirname(os.path.abspath(__file__))
    code = (
        f"import json, time, sys; sys.path.insert(0, {here!r})\n"
        "import bench_dask as b\n"
        "b.solve_part(0, 1000)\n"
        f"t = time.perf_counter(); c = [b.solve_part(i, {rows}) for i in range({parts})]\n"
        "print(json.dumps({'wall': time.perf_counter() - t, 'rss': b.peak_rss_mb(),"
        " 'solved': sum(x[0] for x in c)}))\n"
    )
    env = dict(os.environ, RAYON_NUM_THREADS="1")
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def on_dask(workers: int, parts: int, rows: int) -> dict:
    import logging

    from distributed import Client, LocalCluster

    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=":0", silence_logs=logging.ERROR,
                      env={"RAYON_NUM_THREADS": "1"}) as cluster, Client(cluster) as client:
        here = os.path.dirname(os.path.abspath(__file__))
        client.run(lambda: sys.path.insert(0, here))
        import bench_dask as b

        client.gather(client.map(b.solve_part, range(workers), [1000] * workers, pure=False))  # warm up
        t = time.perf_counter()
        futures = client.map(b.solve_part, range(parts), [rows] * parts, pure=False)
        counts = client.gather(futures)
        wall = time.perf_counter() - t
        rss = max(client.run(b.peak_rss_mb).values())
        threads = set(client.run(lambda: os.environ.get("RAYON_NUM_THREADS")).values())
    return {"wall": wall, "rss": rss, "solved": sum(c[0] for c in counts), "rayon": sorted(threads)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, default=10_000_000)
    ap.add_argument("--partition-rows", type=int, default=1_000_000)
    ap.add_argument("--repeat", type=int, default=1,
                    help="run the three, interleaved, this many times; the best wall time of each is shown")
    args = ap.parse_args()
    parts = max(1, args.rows // args.partition_rows)
    rows = parts * args.partition_rows
    print(f"$ {' '.join([os.path.basename(sys.executable), *sys.argv])}")
    print(f"{rows:,} rows in {parts} partitions of {args.partition_rows:,}; {os.cpu_count()} cores")
    runs = {
        "bare (1 process)": lambda: bare(parts, args.partition_rows),
        "dask, 1 worker process": lambda: on_dask(1, parts, args.partition_rows),
        "dask, 2 worker processes": lambda: on_dask(2, parts, args.partition_rows),
    }
    results: dict[str, dict] = {}
    for _ in range(max(1, args.repeat)):  # interleaved, so that a busy moment of a shared machine hits all
        for name, fn in runs.items():
            r = fn()
            if name not in results or r["wall"] < results[name]["wall"]:
                results[name] = r
    print("| run | wall s | rows/s | peak RSS per process, MB |\n|---|---|---|---|")
    for name, r in results.items():
        assert r["solved"] > 0.99 * rows, r
        print(f"| {name} | {r['wall']:.2f} | {rows / r['wall']:,.0f} | {r['rss']:.0f} |")
    b, d1, d2 = (r["wall"] for r in results.values())
    print(f"speed-up, 2 workers over 1: {d1 / d2:.2f}x; over bare: {b / d2:.2f}x")
    print(f"Dask overhead over bare (1 worker, same threads): {100 * (d1 / b - 1):+.1f} %")


if __name__ == "__main__":
    main()
