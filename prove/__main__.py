"""python -m prove [--params F] [--builds c c_f32] [--json OUT]: Frama-C proofs of both builds.

For each build folder it runs Eva (absence of run-time errors for all inputs, the error order) and WP
(the contract of pam_ftc.h in ACSL, prove/harness/contract.c) and prints, per build and in total,
`N/N properties proven`, then every property that is not, with the tool's verdict and what its proof
would need. prove/plan.py lists the properties.

Exit status: 0 when every property of every build is proven; 1 when one is not; 2 for an operator
mistake or a missing tool (one line; e.g. `apt-get install frama-c-base`). Logs and the tools' files go
to --work (default build/prove/), one folder per build.
"""
from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from . import builds as B
from . import frama as F
from .plan import WHY_NOT, Prop, for_build, frames_for

RUNS_EVA = {"eva_rte": "eva_rte.c", "eva_tanh": "eva_tanh.c", "eva_order": "eva_order.c", "eva_valves": "eva_valves.c"}


class Usage(Exception):
    """An operator mistake (exit status 2)."""


class Strict(Exception):
    """--strict and a params file with plausibility warnings (exit status 3)."""


def needed_runs(props: list[Prop], by_id: dict[str, Prop]) -> dict[str, set[str]]:
    """run -> the ids of the properties it must establish (the selected ones and what they rest on)."""
    runs: dict[str, set[str]] = {}
    todo = list(props)
    while todo:
        p = todo.pop()
        if p.id in runs.get(p.run, set()):
            continue
        runs.setdefault(p.run, set()).add(p.id)
        todo.extend(by_id[n] for n in p.needs if n in by_id)
    return runs


def verdict(p: Prop, results: dict[str, F.RunResult], single: bool) -> tuple[bool, str]:
    """(proven, what the tool said) for one property, from its run's results alone."""
    res = results[p.run]
    if p.names == ("alarms",):
        if res.alarms == 0:
            return True, "Eva: 0 alarms"
        first = f" ({res.alarm_lines[0]})" if res.alarm_lines else ""
        return False, f"Eva: {res.alarms if res.alarms is not None else '?'} alarm(s){first}"
    if p.names == ("frames",):
        bad = {f: res.frames.get(f, "not analysed") for f in frames_for(single) if res.frames.get(f) != "\\nothing"}
        if not bad:
            return True, "Eva/inout: no outputs outside their locals"
        return False, "Eva/inout: " + "; ".join(f"{f} writes {w}" for f, w in bad.items())
    if p.run.startswith("eva"):
        got = [s for n in p.names for s in res.verdicts.get(n, [])]
        if got and all(s == "Valid" for s in got):
            return True, f"Eva: {len(got)} assertion(s) valid"
        return False, "Eva: " + (", ".join(sorted(set(got))) if got else "assertion not reached")
    statuses = {}
    for prefix in p.names:
        hits = {g: s for g, s in res.verdicts.items() if g.startswith(prefix)}
        if not hits:
            return False, f"WP: no goal {prefix}*"
        statuses.update(hits)
    bad = {g: s for g, s in statuses.items() if any(x != "Valid" for x in s)}
    if not bad:
        return True, f"WP: {len(statuses)} goal(s) valid"
    return False, "WP: " + ", ".join(f"{g} {'/'.join(s)}" for g, s in sorted(bad.items()))


def prove_build(build: B.Build, props: list[Prop], work: Path, tools: dict, par: int) -> dict:
    """Every needed run for one build, then each property's verdict (support included)."""
    work.mkdir(parents=True, exist_ok=True)
    by_id = {p.id: p for p in for_build(build.single)}
    runs = needed_runs(props, by_id)
    t0 = time.monotonic()
    results: dict[str, F.RunResult] = {}
    conf = prover = None
    for run in sorted(runs):
        if run in RUNS_EVA:
            extra = ("-eva-use-spec", "pam_ftc_tanhf") if build.single and run != "eva_tanh" else ()
            results[run] = F.eva(run, RUNS_EVA[run], build.path, build.single, work, extra)
        else:
            if conf is None:
                conf, prover = F.why3_config(work, tools), F.prover_id(tools)
            only = tuple(by_id[i].wp_name for i in runs[run])
            results[run] = F.wp(run, build.path, build.single, work, conf, prover, par, only)
    own = {p.id: verdict(p, results, build.single) for p in by_id.values() if p.run in results}
    out = []
    for p in props:
        ok, said = own[p.id]
        weak = [n for n in p.needs if not own.get(n, (False,))[0]]
        if ok and weak:
            ok, said = False, f"{said}, but rests on unproven {', '.join(weak)}"
        out.append({"id": p.id, "item": p.item, "text": p.text, "tool_run": p.run, "proven": ok,
                    "verdict": said, **({"needs": WHY_NOT[p.id]} if not ok and p.id in WHY_NOT else {})})
    return {"build": build.name, "path": str(build.path), "precision": "single" if build.single else "double",
            "seconds": round(time.monotonic() - t0, 1),
            "runs": {r: {"seconds": round(v.seconds, 1), "log": v.log} for r, v in results.items()},
            "properties": out, "proven": sum(p["proven"] for p in out), "total": len(out)}


def parse(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(prog="python -m prove", description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--params", type=Path, default=None,
                    help="prove the C generated from this params file (default: generated/, params/paper.toml)")
    ap.add_argument("--generated", type=Path, default=None,
                    help="root of the build folders instead (a copy of generated/, say)")
    ap.add_argument("--builds", nargs="+", default=["c", "c_f32"], help="build folders to prove (default: c c_f32)")
    ap.add_argument("--properties", nargs="+", default=None, metavar="ID",
                    help="prove only these properties (and what they rest on); ids in prove/plan.py")
    ap.add_argument("--json", type=Path, default=None, help="write the verdicts as JSON to this file")
    ap.add_argument("--strict", action="store_true", help="exit 3 when the params file draws plausibility warnings")
    ap.add_argument("--work", type=Path, default=None, help="logs and the tools' files (default build/prove/)")
    return ap.parse_args(argv)


def run(args: argparse.Namespace) -> int:
    if args.params is not None and args.generated is not None:
        raise Usage("--params and --generated are exclusive")
    if args.params is not None and not args.params.is_file():
        raise Usage(f"--params {args.params}: no such file")
    tools = F.require_tools()
    from derivation.cli import StrictRefusal
    try:
        root = args.generated if args.generated is not None else B.generated_root(args.params, args.strict)
    except StrictRefusal as exc:
        raise Strict(str(exc)) from None
    except Exception as exc:   # the params loader's own refusals (ParamsError, UsageError): one line
        raise Usage(f"--params {args.params}: {exc}") from None
    if not Path(root).is_dir():
        raise Usage(f"{root}: no such folder")
    chosen = [B.check(name, Path(root)) for name in dict.fromkeys(args.builds)]
    plans = []
    for b in chosen:
        props = for_build(b.single)
        if args.properties:
            known = {p.id for p in props}
            unknown = [i for i in args.properties if i not in {q.id for q in for_build(True)}]
            if unknown:
                raise Usage(f"--properties: unknown {', '.join(unknown)} (see prove/plan.py)")
            props = [p for p in props if p.id in args.properties and p.id in known]
        plans.append((b, props))
    work = args.work if args.work is not None else B.ROOT / "build" / "prove"
    try:
        work.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=work).close()
    except OSError as exc:
        raise Usage(f"--work {work}: cannot be written ({exc.strerror})") from None
    t0 = time.monotonic()
    par = 1 if len(plans) > 1 else 2
    with ThreadPoolExecutor(max_workers=2) as pool:
        reports = list(pool.map(lambda bp: prove_build(bp[0], bp[1], work / bp[0].name, tools, par), plans))
    proven, total = sum(r["proven"] for r in reports), sum(r["total"] for r in reports)
    for r in reports:
        print(f"[{r['build']}] {r['precision']}: {r['proven']}/{r['total']} properties proven ({r['seconds']} s)")
        for p in r["properties"]:
            if not p["proven"]:
                print(f"[{r['build']}]   not proven: {p['id']} {p['item']} {p['text']}\n"
                      f"[{r['build']}]     verdict: {p['verdict']}")
                if "needs" in p:
                    print(f"[{r['build']}]     why, and what it needs: {p['needs']}")
    print(f"{proven}/{total} properties proven ({time.monotonic() - t0:.1f} s; logs in {work})")
    if args.json is not None:
        try:
            args.json.parent.mkdir(parents=True, exist_ok=True)
            args.json.write_text(json.dumps({"proven": proven, "total": total, "builds": reports}, indent=2) + "\n")
        except OSError as exc:
            raise Usage(f"--json {args.json}: cannot be written ({exc.strerror})") from None
    return 0 if proven == total else 1


def main(argv: list[str] | None = None) -> int:
    args = parse(argv)
    try:
        return run(args)
    except (Usage, F.ToolError) as exc:
        print(f"prove: error: {exc}", file=sys.stderr)
        return 2
    except Strict as exc:
        print(f"prove: error: {exc}; nothing run", file=sys.stderr)
        return 3
    except KeyboardInterrupt:
        print("prove: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
