"""Corpus scale (issue 12): ``align_corpus`` end to end against the loop a user writes today, and Dask.

Run: ``OPENBLAS_NUM_THREADS=1 python benches/bench_corpus.py [--corpus DIR] [--limit N]`` (default: the 208
takes of ``../shared/mocap/bandai-corpus``, reference ``normal_001``, the default method). In one run:

* the naive loop ``[stylewarp.align(reference, take) for take in takes]`` (one core; it reads the reference
  and fits the basis per take and computes no statistics);
* ``align_corpus(reference, takes, out=table.parquet)`` on all local cores: read, fit once, align, statistics
  (tempo, residual energy per body part, warnings), write the Parquet table and the maps (target ≥ 1.8×
  faster than the loop, on a cold call); the engine is threads of this process;
* the same on a ``dask.distributed.LocalCluster(n_workers=2, processes=True)`` (cluster started before the
  clock; target ≤ 1.5× the local time);
* a scaling model ``T(W) = T0 + N·c/W + ceil(N/s)·o/W`` from the measured per-take cost ``c`` (``threads=1``),
  the Dask overhead per task ``o`` (chunks of one take against chunks of 16) and the fixed cost ``T0``
  (reference, basis, scatter, final write), for AMASS's 11 000 sequences on 1, 8 and 64 workers.
"""

from __future__ import annotations

import argparse
import math
import os
import shutil
import tempfile
import time
import warnings
from pathlib import Path

import stylewarp

HERE = Path(__file__).resolve().parent
DEFAULT_CORPUS = HERE.parent.parent / "shared" / "mocap" / "bandai-corpus"


def timed(fn, *args, **kwargs):
    start = time.perf_counter()
    value = fn(*args, **kwargs)
    return time.perf_counter() - start, value


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--corpus", type=Path, default=DEFAULT_CORPUS)
    parser.add_argument("--limit", type=int, default=None, help="only the first N takes (a quick check)")
    parser.add_argument("--no-dask", action="store_true")
    args = parser.parse_args()
    warnings.simplefilter("ignore", stylewarp.AlignmentWarning)
    reference = args.corpus / "dataset-2_wave-both-hands_normal_001.bvh"
    takes = sorted(str(p) for p in args.corpus.glob("*.bvh"))[: args.limit]
    n = len(takes)
    work = Path(tempfile.mkdtemp(prefix="bench_corpus_"))
    cores = os.cpu_count() or 1
    print(f"{n} takes, {cores} cores, load average {os.getloadavg()[0]:.1f}")
    try:
        naive, _ = timed(lambda: [stylewarp.align(reference, take) for take in takes])
        print(f"naive loop [align(reference, take) for take in takes]: {naive:.2f} s ({naive / n * 1e3:.1f} ms/take)")

        def local(name: str, **kwargs):
            out = work / f"{name}.parquet"
            return timed(stylewarp.align_corpus, reference, takes, out=out, progress=False, **kwargs)

        first, table = local("local-first")
        second, _ = local("local")
        local_time = min(first, second)
        assert table["error"].isna().all()
        print(f"align_corpus local, all cores: first call {first:.2f} s, again {second:.2f} s")
        print(f"  speed-up over the naive loop: {naive / first:.2f}x (first call), {naive / local_time:.2f}x (best)")
        serial, _ = local("serial", threads=1)
        c = serial / n
        print(f"align_corpus threads=1: {serial:.2f} s ({c * 1e3:.1f} ms/take incl. statistics and write)")
        if args.no_dask:
            return
        import pandas as pd
        from distributed import Client, LocalCluster

        start = time.perf_counter()
        with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
            with Client(cluster) as client:
                startup = time.perf_counter() - start
                dask_first, dask_table = local("dask-first", client=client)
                dask_time, _ = local("dask", client=client)
                dask_time = min(dask_time, dask_first)
                one, _ = local("dask-1", client=client, chunk_size=1)
                many, _ = local("dask-16", client=client, chunk_size=16)
        pd.testing.assert_frame_equal(dask_table, table)
        print(f"Dask LocalCluster 2 processes (started in {startup:.1f} s, not counted): {dask_first:.2f} s first, "
              f"best {dask_time:.2f} s = {dask_time / local_time:.2f}x the local time (target <= 1.5x); "
              "table identical to the local one")
        tasks_one, tasks_many = n, math.ceil(n / 16)
        overhead = max(0.0, (one - many) * 2 / (tasks_one - tasks_many))  # 2 workers share the tasks
        fixed = max(0.0, many - n * c / 2 - tasks_many * overhead / 2)
        print(f"model: c = {c * 1e3:.1f} ms/take, Dask overhead o = {overhead * 1e3:.1f} ms/task, "
              f"fixed T0 = {fixed:.2f} s")
        amass = 11_000
        for workers in (1, 8, 64):
            s = 16
            t = fixed + amass * c / workers + math.ceil(amass / s) * overhead / workers
            print(f"  AMASS {amass} sequences of this corpus's length on {workers} workers, chunks of {s}: "
                  f"{t:.0f} s")
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
