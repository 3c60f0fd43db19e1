"""One campaign variant (regressor, robust term) on a cluster, streamed: each task names its batch
(the workers draw the scenarios), results are written and tallied as they arrive; and the recorded
worst trajectories.

``run_variant`` is what the command line runs per variant; ``run_campaign`` is the same run
returning the result columns in memory (for tests and small studies).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from tqdm import tqdm

from .campaign_cluster import session, stream
from .campaign_draw import require_campaign
from .campaign_io import COLUMNS, CsvStream, checkpoint
from .campaign_kernel import ParamsBlob, prepare, run_scenarios, setup, share
from .campaign_summary import Tally, label

BATCH_BYTES = 64 << 20      # default batch: at most this much of a worker's transient arrays per task
BATCH_MAX = 1000


def batch_bytes_per_scenario(params) -> int:
    """A worker's transient bytes per scenario of a batch: the fault values of one block of samples
    (rho, phi and their temporaries, ~6 arrays of BLOCK x substeps x 3 doubles), its phi table, results."""
    from .campaign_draw import phi_columns
    from .campaign_kernel import BLOCK
    c = params.campaign
    return 8 * (6 * BLOCK * c.substeps * 3 + 4 * BLOCK + 2 * phi_columns(c) + 64)


def default_batch(params, n: int, workers: int) -> int:
    """ceil(N / (2 workers)), at most BATCH_MAX and at most BATCH_BYTES of transient arrays per task."""
    cap = max(1, min(BATCH_MAX, BATCH_BYTES // batch_bytes_per_scenario(params)))
    return max(1, min(cap, math.ceil(n / (2 * max(workers, 1)))))


def warm(client, key: str, regressor: str, robust: str, where: str = "", timeout: float = 10.0) -> None:
    """Load the variant on every live worker (one task pinned to each, free to move if it dies), so that
    the variant's time is the campaign's, not the compiler's."""
    workers = list(client.nthreads())
    for _ in stream(client, len(workers), lambda i: client.submit(prepare, key, regressor, robust, workers=[workers[i]],
                                                                    allow_other_workers=True, pure=False),
                    where, timeout):
        pass


def run_variant(client, key: str, n: int, regressor: str, robust: str, batch: int,
                csv_path: Path | None = None, progress: bool = True, where: str = "", timeout: float = 10.0,
                keep: list | None = None, factors=None) -> Tally:
    """Every batch of one variant of the shared params ``key`` (campaign_kernel.share) through the
    cluster; each result goes to the CSV (in scenario order) and the Tally as it arrives, and to
    ``keep`` (a list) when one is given. factors: the drawn parameters to attribute failures to
    (campaign_attribution.factors; None: no attribution)."""
    starts = list(range(0, n, batch))
    tally = Tally(n, regressor, robust, factors)
    out = CsvStream(csv_path, starts) if csv_path is not None else None

    def submit(i: int):
        lo = starts[i]
        return client.submit(run_scenarios, key, n, lo, min(lo + batch, n), regressor, robust, pure=False)
    first = True
    try:
        with tqdm(total=len(starts), desc=f"campaign ({label((regressor, robust))})", unit="batch",
                  disable=not progress) as bar:
            held = (lambda: len(out.waiting)) if out is not None else (lambda: 0)
            for res in stream(client, len(starts), submit, where, timeout, held):
                tally.add(res)
                if keep is not None:
                    keep.append({k: res[k] for k in COLUMNS})
                if out is not None and out.add(res) and first:
                    first = False
                    checkpoint("stream")
                bar.update()
    finally:
        if out is not None:
            out.fh.close()
    if out is not None:
        out.close()
    return tally


def trajectories(client, key: str, n: int, figdata: dict) -> dict:
    """The worst scenarios of every variant (Tally.figure_data), recorded sample by sample on the
    cluster: {(regressor, robust): (title, ids, trajectory)}."""
    jobs = {}
    for variant, d in figdata.items():
        ids, title = d["worst"], d["title"]
        fut = client.submit(run_scenarios, key, n, 0, 0, variant[0], variant[1], [int(i) for i in ids], pure=False)
        jobs[variant] = (title, ids, fut)
    return {key: (title, ids, fut.result()["trajectory"]) for key, (title, ids, fut) in jobs.items()}


def run_campaign(params_path: Path, regressor: str, n: int | None = None, workers: int | None = None,
                 scheduler: str | None = None, batch: int | None = None, progress: bool = True,
                 robust: str | None = None, timeout: float = 10.0) -> dict:
    """Draw, batch, run on Dask, gather; returns the column arrays sorted by scenario id.
    robust: the robust term of eq (20) (None: the file's)."""
    blob = ParamsBlob.read(params_path)
    params = require_campaign(blob.load())
    n = params.campaign.scenarios if n is None else n
    robust = robust or params.controller.robust
    setup(blob, regressor, robust)        # compile once, here, before the workers start
    parts: list = []
    with session(scheduler, workers, timeout) as client:
        b = batch or default_batch(params, n, workers or len(client.nthreads()))
        key = share(client, blob)
        warm(client, key, regressor, robust, scheduler or "the local cluster", timeout)
        run_variant(client, key, n, regressor, robust, b, progress=progress,
                    where=scheduler or "the local cluster", timeout=timeout, keep=parts)
    merged = {k: np.concatenate([p[k] for p in parts]) for k in COLUMNS}
    order = np.argsort(merged["id"], kind="stable")
    return {k: v[order] for k, v in merged.items()}
