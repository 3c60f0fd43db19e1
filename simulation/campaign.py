"""Fault campaigns: the paper's controller (generated C, compiled once) over many drawn scenarios.

`python -m simulation.campaign` (= make campaign) draws N scenarios from the params file's
[campaign] section (seeded: the same file gives the same scenarios), runs each closed loop — the
derived plant chain (derivation/plant.py: fault u = rho v + phi (6), valves (2)-(3) limited to
[u_l_min, u_l_max], plant (7) with its friction) integrated with RK4 between controller samples (ts
from the params file), the generated controller stepping all scenarios of a batch in one C call —
on a Dask cluster (a LocalCluster in this process by default, or --scheduler tcp://HOST:PORT), and
reports per scenario lim sup |s| against that scenario's Theorem 1 bound (23) (a bound of the
continuous-time law, which the sampled loop does not inherit as a guarantee: 'outside' counts what
was observed), RMS and max |e1| over [T/2, T], max |v|, divergence, chattering samples
(simulation.metrics.chattering, counted in the C kernel), saturated samples (|v| at the generated
step's own clamp PAM_FTC_V_MAX), valve-limited samples (u0 +- c_u u at or beyond the valves' range),
the largest |u| requested and the samples with a contraction ratio outside [0, eps_max]. Both robust
terms of eq (20) run by default (--robust): 'paper' against its bound (23), 'sampled' against (23)
with kappa (eps_v + eps_w) in place of kappa eps_v in mu2 (31), the widening's cap. The summary
attributes each kind of failure to the drawn parameters (campaign_attribution). A diverging scenario
is a finding in the results, not a failure of the run.

It streams, in bounded memory at any scale: each batch is drawn when it is submitted, at most two
batches per worker are out, and results go into the output's staging folder and the running
summary as they arrive; the set is published all-or-nothing when complete (derivation.publish).

Modules: campaign_draw (scenarios), campaign_kernel (the C loops, per-worker caches keyed by the
params' SHA-256), campaign_cluster (Dask), campaign_run (one variant), campaign_summary,
campaign_attribution (failure rates per decile of each drawn parameter), campaign_io (CSV, figures,
test hook), campaign_memory (the estimate), campaign_cli (options, main).
"""
from __future__ import annotations

import sys

from derivation.scenario import eq14_lambdas_of  # noqa: F401  (re-exported: the tests rebuild the bound)

from .campaign_cli import EPILOG, TOOL, check_options, main, run  # noqa: F401
from .campaign_cluster import ClusterError  # noqa: F401
from .campaign_draw import draw, draw_plan, draw_slice, phi_columns, phi_of, rho_of  # noqa: F401
from .campaign_io import COLUMNS, csv_text  # noqa: F401
from .campaign_attribution import Attribution, factors  # noqa: F401
from .campaign_kernel import (ACC, BLOCK, ParamsBlob, campaign_library, limits_function, plant_function,  # noqa: F401
                              robust_variant, robust_width, run_batch, v_limit)
from .campaign_run import run_campaign  # noqa: F401
from .campaign_summary import ROBUST, Tally, label, summarize, summary_md  # noqa: F401

if __name__ == "__main__":
    # run from the importable module, so that Dask pickles simulation.campaign_kernel.run_batch, not __main__'s
    from simulation.campaign import run as _run
    sys.exit(_run())
