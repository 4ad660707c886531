"""Sweeps on Dask (loopback): the same table, to the bit, whatever runs it; lost workers."""

from __future__ import annotations

import logging
import os
import signal
import threading
import time

import pyarrow.parquet as pq
import pytest

from usvhunt import sweep

pytestmark = pytest.mark.slow

DATA = {"base": "paper-constant", "runs": 8, "seed": 21, "overrides": {"t_final": 5.0}}


def spec_base(data=DATA):
    spec = sweep.spec_from_dict(data)
    return spec, sweep.base_scenario_data(spec.base)


def table(out):
    return pq.read_table(out / "runs.parquet")


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("ref") / "inprocess"
    # threads=1: the serial kernel, which the workers use, is then in numba's disk cache
    sweep.run_sweep(*spec_base(), out, workers=0, threads=1, chunk_size=1000, figures=False)
    return table(out)


@pytest.fixture(scope="module")
def cluster(reference):
    from distributed import LocalCluster

    with LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        host="127.0.0.1",
        dashboard_address="127.0.0.1:0",  # any free port: 8787 may be taken
        silence_logs=logging.CRITICAL,
        env={"NUMBA_NUM_THREADS": "1"},
    ) as c:
        yield c


def test_local_cluster_gives_the_in_process_table(tmp_path, reference):
    out = tmp_path / "cluster"
    result = sweep.run_sweep(*spec_base(), out, workers=2, chunk_size=1, figures=False)
    assert result.computed == 8
    assert table(out).equals(reference)


def test_existing_scheduler_gives_the_in_process_table(tmp_path, reference, cluster):
    out = tmp_path / "scheduler"
    sweep.run_sweep(
        *spec_base(), out, scheduler=cluster.scheduler_address, chunk_size=3, figures=False
    )
    assert table(out).equals(reference)


def test_unreachable_scheduler_is_a_config_error(tmp_path, monkeypatch):
    monkeypatch.setattr(sweep, "CONNECT_TIMEOUT", 1.0)
    with pytest.raises(sweep.ConfigError, match=r"tcp://127\.0\.0\.1:9"):
        sweep.run_sweep(*spec_base(), tmp_path / "x", scheduler="tcp://127.0.0.1:9", figures=False)


def test_worker_killed_mid_sweep_still_gives_the_complete_table(tmp_path, cluster):
    from distributed import Client

    data = {**DATA, "runs": 60, "overrides": {"t_final": 60.0}}
    ref_out = tmp_path / "ref"
    sweep.run_sweep(*spec_base(data), ref_out, workers=0, threads=1, chunk_size=1000, figures=False)
    out = tmp_path / "killed"
    errors = []

    def target():
        try:
            sweep.run_sweep(
                *spec_base(data),
                out,
                scheduler=cluster.scheduler_address,
                chunk_size=2,
                figures=False,
            )
        except Exception as exc:  # reported below
            errors.append(exc)

    with Client(cluster.scheduler_address) as client:
        pids = client.run(os.getpid)
        thread = threading.Thread(target=target)
        thread.start()
        deadline = time.monotonic() + 120
        while not list((out / "chunks").glob("chunk-*.parquet")):
            assert time.monotonic() < deadline, "no chunk finished"
            time.sleep(0.005)
        finished_at_kill = len(list((out / "chunks").glob("chunk-*.parquet")))
        victim = next(iter(pids.values()))
        os.kill(victim, signal.SIGKILL)
        thread.join(timeout=300)
        assert not thread.is_alive()
        assert not errors, errors
        assert finished_at_kill < 30  # the kill happened mid-sweep
        assert victim not in client.run(os.getpid).values()
    assert table(out).equals(table(ref_out))
