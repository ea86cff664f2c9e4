"""Dask: a sweep on a dask.distributed cluster gives the local table, row for row."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

import pneumo
from pneumo.errors import InputError

distributed = pytest.importorskip("distributed")

VARY = ["cylinder.bore=50mm:100mm:6", "supply.p=3:8:4 bar gauge",
        "cylinder.rod=36mm,55mm"]  # 48 designs, some invalid (rod >= bore)


@pytest.fixture(scope="module")
def cluster():
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as c:
        yield c


def test_dask_client_and_address_give_the_serial_and_parallel_tables(cluster, tmp_path: Path
                                                                     ) -> None:
    serial = pneumo.sweep("S1", VARY, workers=1)
    parallel = pneumo.sweep("S1", VARY, workers=2)
    assert (serial["error"] != "").sum() > 0  # error rows travel too
    with distributed.Client(cluster) as client:
        on_client = pneumo.sweep("S1", VARY, workers=client)
        assert len(client.scheduler_info()["workers"]) == 2
    out = tmp_path / "dask.parquet"
    on_address = pneumo.sweep("S1", VARY, workers=cluster.scheduler_address, out=out)
    for table in (parallel, on_client, on_address):
        assert table.equals(serial)
    assert pneumo.studies.store.read_table(out).equals(serial)


def test_cli_dask_option(cluster, tmp_path: Path) -> None:
    from pneumo import cli

    out = tmp_path / "s.csv"
    code = cli.main(["sweep", "S1", "--vary", VARY[0], "--dask", cluster.scheduler_address,
                     "-o", str(out), "-q"])
    assert code == 0
    assert len(out.read_text().splitlines()) == 1 + 6


def test_unreachable_scheduler_is_an_input_error() -> None:
    from pneumo.studies.executors import connect

    with pytest.raises(InputError, match=re.escape("--dask = 'tcp://127.0.0.1:9'")):
        connect("tcp://127.0.0.1:9", timeout=1.0)
