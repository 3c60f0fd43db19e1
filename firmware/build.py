"""`python -m firmware build`: cross-compile the controller for the Cortex-M4F and measure it."""
from __future__ import annotations

import json
import statistics
from pathlib import Path

from . import analysis, inputs
from .tools import (HARNESS_FLAGS, SRC, Build, ToolError, compile_commands, example_defines, qemu,
                    require)

STEP = "pam_ftc_step"


def params_summary(params) -> dict:
    """Which params file a report section was computed for, and the scenario numbers it used."""
    return {"path": str(params.path), "sha256": params.sha256, "scenario": params.scenario.name,
            "ts": params.simulation.ts, "horizon": params.simulation.horizon,
            "reference": {"amplitude": params.reference.amplitude, "omega": params.reference.omega},
            "initial": {"x1": params.initial.x1, "x2": params.initial.x2},
            "gains": dict(zip(inputs.GAIN_NAMES, inputs.file_gains(params)))}


def build_images(out: Path, source: Path, params) -> dict:
    """Compile and link: the controller object, the example firmware (its scenario from the params
    file, as -D macros) and the PIL harness."""
    require(cross=True)
    b = Build(out, source)
    out.mkdir(parents=True, exist_ok=True)
    ctl = b.controller()
    start = b.startup()
    example = b.link("example", [start, b.cc(SRC / "main_example.c",
                                             HARNESS_FLAGS + example_defines(params)), ctl])
    pil = b.link("pil", [start, b.cc(SRC / "pil_main.c", HARNESS_FLAGS), ctl])
    return {"build": b, "controller": ctl, "startup": start, "example": example, "pil": pil}


def step_footprint(elf: Path, su: Path, ci: Path) -> dict:
    """Flash bytes of pam_ftc_* and of every library function the step can reach, and the
    step's worst-case stack from -fstack-usage + call graph and from the disassembly."""
    syms = analysis.nm_symbols(elf)
    funcs = analysis.disassemble(elf)
    sections = analysis.map_origins(elf.with_suffix(".map"))
    reach = analysis.reachable(STEP, funcs)

    names = sorted({n for n in syms if n.startswith("pam_ftc_")} | set(reach),
                   key=lambda n: syms[n].addr if n in syms else 0)
    rows = []
    for n in names:
        origin = analysis.origin_of(syms[n].addr, sections) if n in syms else "?"
        rows.append({"symbol": n, "bytes": syms[n].size if n in syms else 0, "origin": origin,
                     "library": analysis.library_of(origin), "called_by_step": n in reach,
                     "instructions": funcs[n].n_insns if n in funcs else None})
    own = sum(r["bytes"] for r in rows if r["library"] == "project")
    lib = sum(r["bytes"] for r in rows if r["library"] != "project")
    lib_reach = [r["symbol"] for r in rows if r["called_by_step"] and r["library"] != "project"]

    # Stack, (1): -fstack-usage + -fcallgraph-info: exact for our functions, blind to libm.
    su_table = analysis.read_su(su)
    ci_nodes, ci_edges = analysis.read_ci(ci)
    su_bytes, su_path, su_unknown = analysis.worst_stack(STEP, ci_nodes, ci_edges)
    # (2): the same with the libraries' frames read from their disassembly (push/vpush/sub sp).
    frames = {f: analysis.frame_bytes(funcs[f]) for f in reach}
    frames.update({f: v["bytes"] for f, v in su_table.items() if f in frames})
    edges = {f: analysis.callees(funcs[f], funcs) for f in reach}
    dis_bytes, dis_path, _ = analysis.worst_stack(STEP, frames, edges)

    return {
        "symbols": rows,
        "text_bytes": {"pam_ftc": own, "libraries": lib, "total": own + lib},
        # the link map's sections holding what the step reaches in the libraries: their code, and
        # the data their literal pools point at (newlib's errno: _impure_ptr and its reent block)
        "library_sections": [{"origin": o, "bytes": n} for o, n in
                             analysis.linked_sections(elf, lib_reach)],
        "library_data_sections": [{"origin": o, "bytes": n} for o, n in analysis.linked_sections(
            elf, addresses=[a for f in lib_reach if f in funcs for a in analysis.data_references(funcs[f])])],
        "static_instructions": {"step_and_callees": sum(funcs[f].n_insns for f in reach),
                                "per_function": {f: funcs[f].n_insns for f in reach}},
        "stack_su": {"bytes": su_bytes, "path": su_path, "functions": su_table,
                     "without_su_info": su_unknown,
                     "note": "-fstack-usage + -fcallgraph-info=su; functions without .su info "
                             "(libm) counted as 0" if su_unknown else
                             "-fstack-usage + -fcallgraph-info=su"},
        "stack_disassembly": {"bytes": dis_bytes, "path": dis_path, "frames": frames,
                              "note": ".su frames for the controller, push/vpush/sub sp of the "
                                      "disassembly for library functions"},
    }


def paint_stack(pil_elf: Path, folder: Path, params, timeout: float = 60) -> dict:
    """Run the PIL harness on a probe set (a synthetic closed loop of the params file's scenario and
    the random + hand-made cases with its gains) with the stack below pam_ftc_step painted; its
    high-water mark in bytes."""
    funcs = analysis.disassemble(pil_elf)
    check_painted_callees(funcs, pil_elf.parent / "obj")
    seq, cases = inputs.synthetic_sequence(params), inputs.pil_cases(params)
    inputs.write_inputs(folder, seq, cases, time=False, paint=True)
    p = qemu(pil_elf, folder, timeout)
    if p.returncode != 0:
        raise ToolError(f"stack-painting run failed (QEMU exit {p.returncode}):\n{p.stdout}{p.stderr}")
    vals = read_keyed(folder / inputs.STACK_OUT)
    return {"bytes": vals["stack_bytes"], "painted_region_bytes": vals["paint_bytes"],
            "steps": len(seq) + len(cases),
            "note": "high-water mark below the caller's stack pointer over every step of the probe "
                    "set, on the emulator; authoritative"}


def check_painted_callees(funcs: dict, obj: Path) -> None:
    """The painted region below pil_main.c's run_all is written by pam_ftc_step alone: run_all calls
    nothing else but the controller's setup functions, and pam_ftc_set_gains (once per single-step
    case) needs no more stack than pam_ftc_step's own frame, which every step uses."""
    extra = set(analysis.callees(funcs["run_all"], funcs)) - {
        "pam_ftc_gains_default", "pam_ftc_init", "pam_ftc_set_gains", STEP}
    if extra:
        raise ToolError(f"pil_main.c's run_all calls {sorted(extra)} besides the controller: "
                        "the painted stack would not be pam_ftc_step's alone")
    nodes, edges = analysis.read_ci(obj / "pam_ftc.ci")
    if "pam_ftc_set_gains" in nodes and STEP in nodes:
        setter, path, unknown = analysis.worst_stack("pam_ftc_set_gains", nodes, edges)
        if unknown or nodes[STEP] is None or setter > nodes[STEP]:
            raise ToolError(f"pam_ftc_set_gains needs {setter} B of stack ({' > '.join(path)}), more "
                            f"than pam_ftc_step's own frame ({nodes[STEP]} B): the painted stack "
                            "would not be pam_ftc_step's alone")


def read_keyed(path: Path) -> dict[str, int]:
    out = {}
    for line in path.read_text().splitlines():
        parts = line.split()
        if len(parts) == 2 and not line.startswith("#"):
            out[parts[0]] = int(parts[1])
    return out


def run_example(elf: Path, folder: Path, timeout: float = 60) -> dict:
    """Run the example firmware on QEMU (it stops itself after EXAMPLE_SAMPLES samples). Without
    -icount: its sample timer then runs in real time."""
    folder.mkdir(parents=True, exist_ok=True)
    p = qemu(elf, folder, timeout, icount=False)
    return {"exit_status": p.returncode, "stdout": p.stdout.strip()}


def build(out: Path, source: Path, params, paint: bool = True, example: bool = True) -> dict:
    """The whole `build` command for one params file; returns the "build" section of report.json."""
    require(cross=True, qemu=paint or example)
    img = build_images(out, source, params)
    b: Build = img["build"]
    fp = step_footprint(img["example"], b.obj / "pam_ftc.su", b.obj / "pam_ftc.ci")
    rep = {
        "params": params_summary(params),
        "source": str(source),
        "flags": {**compile_commands(), "example_defines": list(example_defines(params))},
        "example_compile_command": b.commands["main_example"],
        "controller_object": analysis.object_size(img["controller"]),
        "linked_step": {k: fp[k] for k in ("symbols", "text_bytes", "static_instructions")},
        "stack": {"su_callgraph": fp["stack_su"], "disassembly": fp["stack_disassembly"],
                  "painted": None},
        "elf": {"example": str(img["example"]), "pil": str(img["pil"])},
        "elf_size": {"example": analysis.object_size(img["example"]),
                     "pil": analysis.object_size(img["pil"])},
    }
    if paint:
        rep["stack"]["painted"] = paint_stack(img["pil"], out / "paint", params)
    if example:
        rep["example_run"] = run_example(img["example"], out / "example_run")
        if rep["example_run"]["exit_status"] != 0:
            raise ToolError(f"the example firmware exited {rep['example_run']['exit_status']}:\n"
                            f"{rep['example_run']['stdout']}")
    return rep


def report_sha(section) -> str | None:
    """The params file's SHA-256 a report section was computed for: a dict section's
    params.sha256, or the one params_sha256 of every row of a list section (the matrix)."""
    if isinstance(section, dict):
        return section.get("params", {}).get("sha256")
    if isinstance(section, list) and section and all(isinstance(r, dict) for r in section):
        shas = {r.get("params_sha256") for r in section}
        return shas.pop() if len(shas) == 1 else None
    return None


def merge_report(out: Path, section: str, data, drop: tuple[str, ...] = ()) -> Path:
    """Put one section into out/report.json (atomically); sections computed for another params
    file (or unreadable), and those named in drop, are dropped, so that a report never mixes two
    scenarios."""
    from derivation.report import write_atomic
    path = out / "report.json"
    try:
        report = json.loads(path.read_text()) if path.exists() else {}
    except (OSError, ValueError):
        report = {}
    sha = report_sha(data)
    report = {k: v for k, v in report.items() if k not in drop and report_sha(v) == sha}
    report[section] = data
    write_atomic({path: json.dumps(report, indent=2) + "\n"})
    return path


def print_build(rep: dict) -> None:
    pm = rep["params"]
    print(f"{pm['scenario']} ({pm['path']}): ts {pm['ts']:g} s, y_d = {pm['reference']['amplitude']:g} "
          f"cos({pm['reference']['omega']:.4g} t), x(0) = ({pm['initial']['x1']:g}, {pm['initial']['x2']:g})")
    o = rep["controller_object"]
    print(f"controller object {Path(rep['source']).name} (-O2, Cortex-M4F)")
    print(f"  {'text':<44}{o['text']:>8} bytes")
    print(f"  {'data':<44}{o['data']:>8} bytes")
    print(f"  {'bss':<44}{o['bss']:>8} bytes")
    ls = rep["linked_step"]
    print("linked (example.elf): pam_ftc_* and the library functions pam_ftc_step reaches")
    for r in ls["symbols"]:
        tag = r["origin"] if r["library"] != "project" else ""
        print(f"  {r['symbol']:<44}{r['bytes']:>8} bytes  {tag}")
    t = ls["text_bytes"]
    print(f"  {'total (pam_ftc ' + str(t['pam_ftc']) + ' + libraries ' + str(t['libraries']) + ')':<44}"
          f"{t['total']:>8} bytes")
    st = rep["stack"]
    su = st["su_callgraph"]
    print("worst-case stack of pam_ftc_step")
    print(f"  {'.su + call graph':<44}{su['bytes']:>8} bytes  " + " > ".join(su["path"])
          + (f"; no .su for {', '.join(su['without_su_info'])} (counted as 0)" if su["without_su_info"] else ""))
    d = st["disassembly"]
    print(f"  {'.su + disassembly of the libraries':<44}{d['bytes']:>8} bytes  "
          + " > ".join(f"{f} {d['frames'][f]}" for f in d["path"]))
    if st["painted"]:
        print(f"  {'painted on the emulator (authoritative)':<44}{st['painted']['bytes']:>8} bytes")
    si = ls["static_instructions"]
    print(f"  {'static instructions, step and callees':<44}{si['step_and_callees']:>8}")
    if "example_run" in rep:
        print(f"example firmware on QEMU: exit {rep['example_run']['exit_status']}: "
              f"{rep['example_run']['stdout']}")


def summarize_icount(values: list[float]) -> dict:
    return {"median": statistics.median(values), "max": max(values), "min": min(values),
            "mean": statistics.fmean(values), "n": len(values)}
