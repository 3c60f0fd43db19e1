"""`python -m simulation.campaign`: options, the refusals made before any work, and the run.

Everything an operator can get wrong is found before a cluster starts or a file is written: numbers
out of range, a malformed --scheduler, an --out that cannot be written or holds other files than a
campaign's, a request whose memory would exceed the machine (the estimate is in the message). Then
the run publishes all-or-nothing (derivation.publish): the result CSVs stream into a staging folder
as batches arrive, the summary (with the failure attribution) and figures follow, and only a complete
set replaces the old one.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import re
import resource
import sys
import time
from pathlib import Path

from derivation import cli
from derivation.report import defaults_block, defaults_json
from derivation.params import DEFAULT_PARAMS, SAMPLES_MAX, SCENARIOS_MAX
from derivation.plant import contraction_range, valve_range, valve_range_declared

from . import campaign_memory as memory
from .campaign_cluster import ClusterError, session
from .campaign_draw import require_campaign
from .campaign_attribution import factors as attribution_factors
from .campaign_io import checkpoint, plots
from .campaign_kernel import ParamsBlob, setup, share, v_limit
from .campaign_run import default_batch, run_variant, trajectories, warm
from .campaign_summary import BOUND_NOTE, DEFINITIONS, ROBUST, summary_md
from .metrics import JUMP

ROOT = Path(__file__).resolve().parent.parent
TOOL = "python -m simulation.campaign"
WORKERS_MAX = 64
EXIT_CLUSTER = 3
OURS = re.compile(r"results_[a-z_]+\.csv|summary\.json|summary\.md|hist_final_error\.png|worst_trajectories\.png"
                  r"|attribution\.(?:png|svg)|src")
SCHEDULER = re.compile(r"(?:tcp://)?(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9](?:[A-Za-z0-9.-]*[A-Za-z0-9])?):([0-9]{1,5})")
EPILOG = ("exit status: 0 done (diverging scenarios and scenarios outside the bound are findings in the results); "
          "1 failure; 2 bad params file or option, or a request larger than this machine's memory (nothing "
          "written); 3 the Dask cluster failed: the scheduler cannot be reached or was lost, or no worker is live, "
          "within --timeout (old results kept); 130 interrupted (old results kept).")


class _Parser(argparse.ArgumentParser):
    def error(self, message):   # one line and exit 2 (through cli.guarded), not usage + message
        raise cli.UsageError(message)


def parser() -> argparse.ArgumentParser:
    from . import campaign
    ap = _Parser(prog=TOOL, description=campaign.__doc__.split("\n\n")[0], epilog=EPILOG)
    ap.add_argument("--params", type=Path, default=DEFAULT_PARAMS, help="params TOML file (default: %(default)s)")
    ap.add_argument("--scenarios", type=int, default=None, help="number of scenarios (default: [campaign] scenarios)")
    ap.add_argument("--horizon", type=float, default=None, help="simulated time per scenario, s "
                                                                "(default: [campaign] horizon)")
    ap.add_argument("--regressor", choices=["paper", "reference", "both"], default="both")
    ap.add_argument("--robust", choices=[*ROBUST, "both"], default="both",
                    help="robust term of eq (20): the paper's, the sampled-safe widening, or both (default)")
    ap.add_argument("--workers", type=int, default=None, help="LocalCluster workers (default: CPU count)")
    ap.add_argument("--scheduler", default=None,
                    help="address of an existing Dask scheduler, tcp://HOST:PORT (default: Dask's "
                         "scheduler-address setting, e.g. DASK_SCHEDULER_ADDRESS; without one a LocalCluster)")
    ap.add_argument("--timeout", type=float, default=10.0,
                    help="seconds to reach the scheduler, and to wait for a live worker (default: %(default)s)")
    ap.add_argument("--batch", type=int, default=None,
                    help="scenarios per task (default: N/(2 workers), at most 1000 and 64 MiB of a worker's arrays)")
    ap.add_argument("--out", type=Path, default=None,
                    help="output folder, replaced as a whole by each run (default: build/campaign for "
                         "params/paper.toml, build/<stem>/campaign for any other file)")
    ap.add_argument("--no-plots", action="store_true", help="skip the figures")
    ap.add_argument("--quiet", action="store_true", help="no progress bar")
    ap.add_argument("--strict", action="store_true", help=cli.STRICT_HELP)
    return ap


def check_options(args) -> None:
    """Refuse out-of-range numbers and a malformed scheduler address (syntax only). Without --scheduler,
    Dask's own scheduler-address setting (DASK_SCHEDULER_ADDRESS) names the cluster, if set."""
    if args.scheduler is None:
        import dask
        args.scheduler = dask.config.get("scheduler-address", None) or None
    for opt, v, lo, hi in (("--scenarios", args.scenarios, 1, None), ("--workers", args.workers, 1, WORKERS_MAX),
                           ("--batch", args.batch, 1, None)):
        if v is not None and (v < lo or hi is not None and v > hi):
            raise cli.UsageError(f"{opt} = {v}: must be >= {lo}" + (f" and <= {hi}" if hi is not None else ""))
    for opt, v in (("--timeout", args.timeout), ("--horizon", args.horizon)):
        if v is not None and not (math.isfinite(v) and v > 0):
            raise cli.UsageError(f"{opt} = {v}: must be a finite number > 0")
    if args.scheduler is not None:
        m = SCHEDULER.fullmatch(args.scheduler)
        if not m or not 1 <= int(m.group(2)) <= 65535:
            raise cli.UsageError(f"--scheduler = {args.scheduler[:80]!r}: not an address tcp://HOST:PORT or HOST:PORT")


def with_horizon(params, horizon: float | None):
    """The params with --horizon in place of [campaign] horizon, under the file's own rules for it."""
    if horizon is None:
        return params
    ts, sub = params.simulation.ts, params.campaign.substeps
    if horizon < ts:
        raise cli.UsageError(f"--horizon = {horizon!r}: must be >= simulation.ts = {ts!r} (one sample)")
    if horizon / ts > SAMPLES_MAX or horizon / ts * sub > 10 * SAMPLES_MAX:
        raise cli.UsageError(f"--horizon = {horizon!r}: horizon/ts = {horizon / ts:.3g} samples exceeds "
                             f"{SAMPLES_MAX:.0e} (or 1e8 plant steps with substeps = {sub})")
    return dataclasses.replace(params, campaign=dataclasses.replace(params.campaign, horizon=horizon))


def check_out_folder(out: Path) -> Path:
    """--out is writable, its parent too (the staging folder goes there), and it holds only a campaign's
    files: each run replaces the whole folder."""
    out = cli.check_out(out)
    cli.check_out(out.parent, "--out's parent folder")
    if out.is_dir():
        foreign = sorted(p.name for p in out.iterdir() if not OURS.fullmatch(p.name))
        if foreign:
            raise cli.UsageError(f"--out = {str(out)[:80]!r}: holds {len(foreign)} file(s) that are not a campaign's "
                                 f"(first: {foreign[0][:40]!r}); a run replaces the whole folder, so name a new or "
                                 "empty folder, or a previous campaign's")
    return out


def check_memory(params, n: int, batch: int, workers: int, local: bool) -> None:
    """Refuse a request over SCENARIOS_MAX or over this machine's memory, with the estimate."""
    est = memory.estimate(params, n, batch, workers)
    have = memory.available()
    need = est["local"] if local else est["client"]
    if n > SCENARIOS_MAX:
        raise cli.UsageError(f"--scenarios = {n}: must be <= {SCENARIOS_MAX} (it would need "
                             f"{memory.describe(est, workers, local)}; {have / memory.GIB:.3g} GiB available); "
                             "run several campaigns with other [campaign] seed values")
    if need > have:
        raise cli.UsageError(f"{n} scenarios in batches of {batch} would need {memory.describe(est, workers, local)}, "
                             f"more than the {have / memory.GIB:.3g} GiB available; lower --batch or --workers")


def check_cluster_memory(client, params, n: int, batch: int, scheduler: str | None) -> None:
    """On a cluster started by hand, refuse a batch whose worker memory exceeds the workers' limit."""
    limit = memory.worker_limit(client) if scheduler else None
    need = memory.estimate(params, n, batch, 1)["worker"]
    if limit is not None and need > limit:
        raise cli.UsageError(f"--batch {batch} would need about {need / memory.GIB:.3g} GiB per worker, more than the "
                             f"{limit / memory.GIB:.3g} GiB memory limit of the workers at {scheduler}; lower --batch")


def _peak_rss(client) -> dict:
    """Peak resident memory, MiB: this process and the largest worker's (getrusage maxrss)."""
    def mine() -> int:
        import resource as r
        return r.getrusage(r.RUSAGE_SELF).ru_maxrss
    try:
        workers = list(client.run(mine).values())
    except Exception:        # a worker gone at the very end: report what this process knows
        workers = []
    me = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return {"client": round(me / 1024, 1), "workers": round(max(workers) / 1024, 1) if workers else None}


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    check_options(args)
    params = with_horizon(require_campaign(cli.load_for_run(args.params, args.strict)), args.horizon)
    out = check_out_folder(args.out if args.out is not None else cli.default_out(
        params, ROOT / "build" / "campaign", "campaign"))
    n = params.campaign.scenarios if args.scenarios is None else args.scenarios
    local = args.scheduler is None
    workers = args.workers or os.cpu_count() or 1
    batch = args.batch or default_batch(params, n, workers)
    check_memory(params, n, batch, workers, local)
    blob = ParamsBlob.read(args.params)
    if blob.sha256 != params.sha256:
        raise cli.UsageError(f"--params = {str(args.params)[:80]!r}: the file changed while it was read; run again")
    blob = dataclasses.replace(blob, horizon=args.horizon)
    cli.announce(params)
    regs = ["reference", "paper"] if args.regressor == "both" else [args.regressor]
    robs = list(ROBUST) if args.robust == "both" else [args.robust]
    for rob in robs:
        for reg in regs:
            setup(blob, reg, rob)            # compile every variant here, once, before the workers start
    try:
        md = _run(args, params, blob, out, n, batch, regs, robs)
    except ClusterError as exc:
        print(f"{TOOL}: error: {exc}; the old results in {out} are kept", file=sys.stderr)
        return EXIT_CLUSTER
    print(md)
    print(f"wrote {out}/results_*.csv, summary.json, summary.md" + ("" if args.no_plots else " and figures"))
    return 0


def _run(args, params, blob, out: Path, n: int, batch: int, regs: list, robs: list) -> str:
    """The campaign into a staging folder, published when complete; returns the summary's Markdown."""
    from derivation.publish import publishing
    where = args.scheduler or "the local cluster"
    name = (lambda reg, rob: f"results_{reg}_{rob}.csv") if len(robs) > 1 else (lambda reg, rob: f"results_{reg}.csv")
    rows, figdata = {}, {}
    fs = attribution_factors(params)
    with publishing(out.parent, [out.name], TOOL) as stage, session(args.scheduler, args.workers,
                                                                     args.timeout) as client:
        folder = stage[out.name]
        check_cluster_memory(client, params, n, batch, args.scheduler)
        key = share(client, blob)
        for i, (rob, reg) in enumerate((rob, reg) for rob in robs for reg in regs):
            if i:
                checkpoint("between")
            warm(client, key, reg, rob, where, args.timeout)
            t0 = time.perf_counter()
            tally = run_variant(client, key, n, reg, rob, batch, folder / name(reg, rob), not args.quiet, where,
                                args.timeout, factors=fs)
            rows[reg, rob] = tally.row(time.perf_counter() - t0)
            figdata[reg, rob] = tally.figure_data()
            tally.release()
        rows = [rows[reg, rob] for reg in regs for rob in robs]
        figdata = {(reg, rob): figdata[reg, rob] for reg in regs for rob in robs}
        figs = {} if args.no_plots else plots(figdata, trajectories(client, key, n, figdata),
                                              params.scenario.name, rows)
        v_max = v_limit(params)
        valves, eps = valve_range(params), contraction_range(params)
        md = summary_md(rows, params.scenario.name, v_max, valves, eps[1])
        summary = {"params": Path(params.path).name, "scenario": params.scenario.name, "jump_v": JUMP,
                   "v_max": v_max if math.isfinite(v_max) else None,
                   "valve_range_v": list(valves) if valve_range_declared(params) else None,   # null: no [actuator]
                   "contraction_range": list(eps), "bound": BOUND_NOTE, "definitions": DEFINITIONS, "rows": rows,
                   "figures": list(figs), "horizon": params.campaign.horizon, "batch": batch,
                   "peak_rss_mib": _peak_rss(client), "defaults_used": defaults_json(params)}
        if summary["defaults_used"]:
            md += "\n".join(defaults_block(summary["defaults_used"])) + "\n"
        for fname, data in figs.items():
            (folder / fname).write_bytes(data)
        (folder / "summary.json").write_text(json.dumps(summary, indent=2, allow_nan=False) + "\n")
        (folder / "summary.md").write_text(md)
        checkpoint("written")
    return md


def run(argv: list[str] | None = None) -> int:
    """main under derivation.cli.guarded: refusals exit 2, an interrupt 130, nothing a traceback."""
    return cli.guarded(TOOL, main, argv)
