"""hvrs.distributed.sweep on a real dask.distributed LocalCluster (2 worker processes, loopback)."""

import pandas as pd
import pytest

import hvrs
import hvrs.distributed
from test_api import SMALL


@pytest.fixture(scope="module")
def client():
    distributed = pytest.importorskip("distributed")
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None)
    c = distributed.Client(cluster)
    yield c
    c.close()
    cluster.close()


def test_distributed_sweep_equals_the_local_one(client):
    local = hvrs.sweep(SMALL)
    remote = hvrs.distributed.sweep(SMALL, client, shards=5)
    pd.testing.assert_frame_equal(local, remote)
    assert remote.attrs["reference"] == local.attrs["reference"]


def test_workers_run_on_the_threads_dask_gave_them(client):
    futures = [client.submit(hvrs.distributed._worker_threads, pure=False) for _ in range(4)]
    assert client.gather(futures) == [1, 1, 1, 1]
    assert hvrs.distributed._worker_threads() is None


def test_a_distributed_grid_is_the_same_dataset(client):
    pytest.importorskip("xarray")
    local = hvrs.sweep(SMALL, as_xarray=True)
    remote = hvrs.to_xarray(hvrs.distributed.sweep(SMALL, client, shards=3))
    assert remote.equals(local) and dict(remote.sizes) == dict(local.sizes)
