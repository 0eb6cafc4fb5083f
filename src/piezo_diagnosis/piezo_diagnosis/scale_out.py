# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Run independent jobs (blind cases, recordings) on Dask distributed, results in input order.

The studies and the batch diagnosis hand each case to :func:`map_in_order`:

* ``workers=0``: in this process, one after the other (the reference for "same results");
* ``workers=N``: a :class:`distributed.LocalCluster` of N single-threaded worker processes,
  started and stopped around the call (about 1 s here);
* ``scheduler="tcp://host:8786"``: a cluster someone already runs (``dask scheduler`` and
  ``dask worker`` on other machines). Its workers need this workspace's environment
  (``source env.sh``) and must see the same paths: the jobs read their inputs and write
  their reports on the workers' file system, so use a shared one. Start them without
  distributed's ``MALLOC_TRIM_THRESHOLD_`` (see :func:`worker_environment`): a Dask config
  file (``~/.config/dask/piezo.yaml``, or any file ``DASK_CONFIG`` names) with
  ``distributed: {nanny: {pre-spawn-environ: {MALLOC_TRIM_THRESHOLD_: null}}}``.

Every job is a pure function of its arguments (its seed included), so a serial and a
distributed run give the same results, bit for bit, timings apart (``test_scale_out.py``
compares the two, :func:`without_timings` leaving the timings out).
"""
from __future__ import annotations

import argparse
import contextlib
import logging
from collections.abc import Callable, Iterable


def without_timings(obj):
    """A study's or report's JSON without its wall times (keys ending in ``elapsed_s``): what a
    serial and a distributed run must agree on, bit for bit.
    """
    if isinstance(obj, dict):
        return {k: without_timings(v) for k, v in obj.items() if not k.endswith("elapsed_s")}
    if isinstance(obj, list):
        return [without_timings(v) for v in obj]
    return obj


def add_arguments(ap: argparse.ArgumentParser, default_workers: int = 2, jobs_help: str = "") -> None:
    """``--jobs`` and ``--scheduler``, the same on every command that scales out."""
    ap.add_argument("--jobs", type=int, default=default_workers, metavar="N",
                    help=f"local Dask worker processes (default {default_workers}); 0 runs every job in this "
                         f"process, one after the other{jobs_help}")
    ap.add_argument("--scheduler", metavar="ADDRESS",
                    help="a running Dask scheduler (e.g. tcp://host:8786) instead of a local cluster; its workers "
                         "need this environment and the same file paths")


def check_arguments(ap: argparse.ArgumentParser, args) -> None:
    if args.jobs < 0:
        ap.error(f"--jobs {args.jobs}: need 0 (serial) or more workers")


def worker_environment() -> dict:
    """What the nanny sets before a local worker starts: distributed's defaults without
    ``MALLOC_TRIM_THRESHOLD_``.

    Setting glibc's trim threshold at all (distributed sets 65536 to hand memory back sooner)
    also switches off glibc's adaptive mmap threshold, so every array above 128 KiB is
    mmap'ed and unmapped again: the diagnosis of a 30 s blind case took 36 s instead of 21 s
    with it (measured, ``bench/scale_out.py``).
    """
    import dask
    return {**dask.config.get("distributed.nanny.pre-spawn-environ"), "MALLOC_TRIM_THRESHOLD_": None}


@contextlib.contextmanager
def _client(workers: int, scheduler: str | None):
    import dask
    from distributed import Client, LocalCluster
    if scheduler:
        with Client(scheduler, timeout="30s") as client:
            yield client
        return
    # Processes, one thread each: the jobs are numpy/numba work that holds the GIL in places.
    with dask.config.set({"distributed.nanny.pre-spawn-environ": worker_environment()}), \
            LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                         silence_logs=logging.WARNING) as cluster, Client(cluster) as client:
        yield client


def map_in_order(fn: Callable, items: Iterable, workers: int = 2, scheduler: str | None = None,
                 desc: str = "jobs", progress: bool = True) -> list:
    """``[fn(item) for item in items]``, on Dask workers unless ``workers == 0`` and no scheduler.

    A job that raises stops the run with its exception (the remaining jobs are cancelled with the
    cluster). ``progress`` shows a tqdm bar over finished jobs (on a terminal only).
    """
    from tqdm import tqdm
    items = list(items)
    bar = tqdm(total=len(items), desc=desc, disable=None if progress else True)
    with bar:
        if workers == 0 and not scheduler:
            results = []
            for item in items:
                results.append(fn(item))
                bar.update()
            return results
        from distributed import as_completed
        with _client(workers, scheduler) as client:
            # pure=False: every job runs, even if two items hash alike.
            futures = client.map(fn, items, pure=False)
            position = {f.key: i for i, f in enumerate(futures)}
            results = [None] * len(items)
            for future in as_completed(futures):
                results[position[future.key]] = future.result()
                bar.update()
            return results
