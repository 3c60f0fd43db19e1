"""How much memory a campaign needs, estimated before it starts, against what the machine has.

The client keeps 17 bytes per scenario (for the variant running, the two columns and the flags of
its exact median and percentile, see campaign_summary) plus the results in flight; each worker, its
base, the draw plan (the profile choices: 2 bytes per scenario, 16 more while they are drawn) and
WINDOW_PER_WORKER tasks of transient arrays (campaign_run.batch_bytes_per_scenario). The bases are
the resident sizes measured here (imports, the compiled library, Dask), rounded up; the arrays are
overestimated (about 4x), so the estimate errs on the safe side.
"""
from __future__ import annotations

import os

from .campaign_cluster import WINDOW_PER_WORKER
from .campaign_io import COLUMNS
from .campaign_run import batch_bytes_per_scenario

CLIENT_BASE = 250 << 20     # the client process: numpy, SymPy, CasADi, Dask, a LocalCluster's scheduler (~150 MiB here)
WORKER_BASE = 200 << 20     # one worker process with the library loaded (~130 MiB here)
CLIENT_PER_SCENARIO = 17
WORKER_PER_SCENARIO = 18
GIB = float(1 << 30)


def available() -> int:
    """Bytes this machine can give without swapping (MemAvailable), or its physical memory."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")


def estimate(params, n: int, batch: int, workers: int) -> dict:
    """Bytes: 'client' (this process), 'worker' (each), 'local' (client + workers on this machine)."""
    c = params.campaign
    from .campaign_draw import phi_columns
    batch = min(batch, n)
    window = WINDOW_PER_WORKER * workers * batch
    cols = len(COLUMNS)
    per_batch_io = 8 * (2 * cols + 14 + phi_columns(c))      # a result and a drawn batch, per scenario
    client = CLIENT_BASE + CLIENT_PER_SCENARIO * n + window * 8 * 2 * cols
    worker = (WORKER_BASE + WORKER_PER_SCENARIO * n
              + WINDOW_PER_WORKER * batch * (batch_bytes_per_scenario(params) + per_batch_io))
    return {"client": client, "worker": worker, "local": client + workers * worker}


def describe(est: dict, workers: int, local: bool) -> str:
    """The estimate in words (GiB)."""
    text = f"about {est['client'] / GIB:.3g} GiB here, {est['worker'] / GIB:.3g} GiB per worker"
    if local:
        text += f", {est['local'] / GIB:.3g} GiB with {workers} local workers"
    return text


def worker_limit(client) -> int | None:
    """The smallest memory limit of the cluster's live workers (bytes), None when none is set."""
    try:
        info = client.scheduler_info(n_workers=-1)["workers"]
    except Exception:
        return None
    limits = [w.get("memory_limit") or 0 for w in info.values()]
    return min((x for x in limits if x), default=None)
