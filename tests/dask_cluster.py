"""The Dask cluster the sweep tests run on (``distributed.LocalCluster``): worker processes of one thread each on
127.0.0.1, their scratch folder in the test's ``tmp_path``, no dashboard, and the scheduler's HTTP server -- which it
starts without a dashboard too, for its health and metrics routes -- on a free port: Dask's default 8787 is one
port, and the clusters of tests running at once in other xdist workers asked for it too ("Port 8787 is already in
use")."""

from __future__ import annotations

from pathlib import Path


def local_cluster(tmp_path: Path, n_workers: int = 2):
    import distributed

    return distributed.LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                                    dashboard_address=None, scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
                                    local_directory=str(tmp_path / "dask-scratch"))
