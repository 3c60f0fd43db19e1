"""Reading the build products: sizes, symbols, disassembly, call graph, stack usage, link map."""
from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

from .tools import run

# ---------------------------------------------------------------- size / nm ----------


def object_size(obj: Path) -> dict:
    """text, data, bss of an object or ELF (arm-none-eabi-size, Berkeley format), bytes."""
    lines = run(["arm-none-eabi-size", "-B", obj]).stdout.strip().splitlines()
    text, data, bss = (int(v) for v in lines[1].split()[:3])
    return {"text": text, "data": data, "bss": bss}


@dataclass
class Symbol:
    name: str
    addr: int
    size: int
    kind: str       # nm's type letter


def nm_symbols(path: Path) -> dict[str, Symbol]:
    """Symbols with a size (arm-none-eabi-nm --print-size)."""
    out = {}
    for line in run(["arm-none-eabi-nm", "--print-size", "--defined-only", path]).stdout.splitlines():
        parts = line.split()
        if len(parts) == 4:
            addr, size, kind, name = parts
            out[name] = Symbol(name, int(addr, 16), int(size, 16), kind)
    return out


# ---------------------------------------------------------------- disassembly ----------

@dataclass
class Function:
    name: str
    addr: int
    insns: list[tuple[int, str, str]] = field(default_factory=list)   # (addr, mnemonic, operands)

    @property
    def n_insns(self) -> int:
        return sum(1 for _, m, _ in self.insns if not m.startswith("."))


_FUNC = re.compile(r"^([0-9a-f]+) <([^>]+)>:$")
_INSN = re.compile(r"^\s+([0-9a-f]+):\s+(\S+)\s*(.*)$")
_TARGET = re.compile(r"^([0-9a-f]+)\s+<([^>+]+)(\+0x[0-9a-f]+)?>")


def disassemble(elf: Path) -> dict[str, Function]:
    """Every function of the ELF's .text, instruction by instruction."""
    funcs: dict[str, Function] = {}
    cur = None
    text = run(["arm-none-eabi-objdump", "-d", "--no-show-raw-insn", "-j", ".text", elf],
               timeout=300).stdout
    for line in text.splitlines():
        m = _FUNC.match(line)
        if m:
            cur = funcs.setdefault(m.group(2), Function(m.group(2), int(m.group(1), 16)))
            continue
        m = _INSN.match(line)
        if m and cur is not None:
            cur.insns.append((int(m.group(1), 16), m.group(2), m.group(3).split(";")[0].strip()))
    return funcs


def callees(f: Function, funcs: dict[str, Function]) -> list[str]:
    """Functions f branches to (bl, blx, and tail-call b / b.w / conditional branches)."""
    out = []
    for _, mnem, ops in f.insns:
        if not mnem.startswith("b") or mnem.startswith(("bic", "bfc", "bfi", "bkpt")):
            continue
        m = _TARGET.match(ops)
        if m and m.group(2) != f.name and m.group(3) is None and m.group(2) in funcs:
            if m.group(2) not in out:
                out.append(m.group(2))
    return out


def reachable(root: str, funcs: dict[str, Function]) -> list[str]:
    """root and everything it may call, depth first, in discovery order."""
    seen, todo = [], [root]
    while todo:
        f = todo.pop()
        if f in seen or f not in funcs:
            continue
        seen.append(f)
        todo.extend(reversed(callees(funcs[f], funcs)))
    return seen


def _reglist_bytes(ops: str) -> int:
    m = re.search(r"\{([^}]*)\}", ops)
    if not m:
        return 0
    total = 0
    for item in m.group(1).split(","):
        item = item.strip()
        r = re.fullmatch(r"([rsd])(\d+)-[rsd](\d+)", item)
        if r:
            n = int(r.group(3)) - int(r.group(2)) + 1
            total += n * (8 if r.group(1) == "d" else 4)
        elif item:
            total += 8 if item.startswith("d") else 4
    return total


def frame_bytes(f: Function) -> int:
    """Static stack frame of a function from its instructions: every push / vpush / stmdb sp! /
    sub sp / pre-indexed store to sp (an upper bound if the function pushes on several paths)."""
    total = 0
    for _, mnem, ops in f.insns:
        base = mnem.split(".")[0]
        if base in ("push", "vpush"):
            total += _reglist_bytes(ops)
        elif base in ("stmdb", "stmfd", "vstmdb") and ops.startswith("sp!"):
            total += _reglist_bytes(ops)
        elif base in ("sub", "subw") and re.match(r"sp,\s*(sp,\s*)?#", ops):
            total += int(re.search(r"#(\d+)", ops).group(1))
        elif base in ("str", "strd", "vstr") and re.search(r"\[sp,\s*#-(\d+)\]!", ops):
            total += int(re.search(r"\[sp,\s*#-(\d+)\]!", ops).group(1))
    return total


# ---------------------------------------------------------------- -fstack-usage / callgraph --

def read_su(path: Path) -> dict[str, dict]:
    """A .su file: function -> {"bytes", "qualifier"} (static, dynamic, bounded)."""
    out = {}
    for line in path.read_text().splitlines():
        loc, nbytes, qual = line.rsplit("\t", 2)
        out[loc.rsplit(":", 1)[1]] = {"bytes": int(nbytes), "qualifier": qual}
    return out


def read_ci(path: Path) -> tuple[dict[str, int | None], dict[str, list[str]]]:
    """A -fcallgraph-info=su file (VCG): function -> stack bytes (None: no .su info, e.g. an
    external libm function) and function -> callees."""
    def name(title: str) -> str:
        return title.rsplit(":", 1)[-1]
    nodes: dict[str, int | None] = {}
    edges: dict[str, list[str]] = {}
    text = path.read_text()
    for m in re.finditer(r'node: \{ title: "([^"]+)" label: "([^"]*)"', text):
        b = re.search(r"\\n(\d+) bytes", m.group(2))
        nodes[name(m.group(1))] = int(b.group(1)) if b else None
    for m in re.finditer(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"', text):
        edges.setdefault(name(m.group(1)), []).append(name(m.group(2)))
    return nodes, edges


def worst_stack(root: str, frame: dict[str, int | None], edges: dict[str, list[str]]):
    """Worst-case stack of root over the call graph: (bytes, path, unknown functions on the way).
    A function with frame None contributes 0 and is listed as unknown."""
    unknown: list[str] = []

    def walk(f: str, stack: tuple[str, ...]) -> tuple[int, list[str]]:
        if f in stack:
            raise ValueError(f"recursion through {f}: no static stack bound")
        own = frame.get(f)
        if own is None:
            if f not in unknown:
                unknown.append(f)
            own = 0
        best, best_path = 0, []
        for c in edges.get(f, []):
            b, p = walk(c, stack + (f,))
            if b > best or not best_path:
                best, best_path = b, p
        return own + best, [f] + best_path

    total, path = walk(root, ())
    return total, path, unknown


# ---------------------------------------------------------------- link map ----------

_MAP_SECTION = re.compile(r"^ (\.\S+)?\s+0x([0-9a-f]+)\s+0x([0-9a-f]+)\s+(\S.*)$")
_MAP_NAME = re.compile(r"^ (\.\S+)\s*$")          # a long input-section name, its numbers below
_UNALLOCATED = (".debug", ".comment", ".ARM.attributes", ".stab", ".note", ".gnu.attributes")


def map_origins(map_file: Path) -> list[tuple[int, int, str]]:
    """Input sections of the link map that occupy memory: (address, size, file that provided it).
    Debug and note sections, whose addresses start at 0 like the code's, are left out."""
    out = []
    lines = map_file.read_text().splitlines()
    try:
        start = next(i for i, l in enumerate(lines) if l.startswith("Linker script and memory map"))
    except StopIteration:
        return out
    pending = None
    for line in lines[start:]:
        m = _MAP_NAME.match(line)
        if m:
            pending = m.group(1)
            continue
        m = _MAP_SECTION.match(line)
        name, pending = (m.group(1) or pending) if m else None, None
        if not m or (name or "").startswith(_UNALLOCATED):
            continue
        if int(m.group(3), 16) > 0 and not m.group(4).startswith(("load address", "*")):
            out.append((int(m.group(2), 16), int(m.group(3), 16), m.group(4).strip()))
    return out


def origin_of(addr: int, sections: list[tuple[int, int, str]]) -> str:
    """The archive member or object that holds addr, shortened (libm.a(lib_a-sf_tanh.o))."""
    for a, n, f in sections:
        if a <= addr < a + n:
            return re.sub(r"^.*/", "", f)
    return "?"


def linked_sections(elf: Path, symbols: list[str] = (), addresses: list[int] = ()) -> list[tuple[str, int]]:
    """The input sections of the link (from elf's .map) that hold these symbols or addresses, each
    once: (origin, bytes). Their sum is the memory they cost, without counting twice the entry
    points that share one section (libgcc's __aeabi_dsub and __adddf3)."""
    syms, sections = nm_symbols(elf), map_origins(elf.with_suffix(".map"))
    wanted = [syms[n].addr & ~1 for n in symbols if n in syms] + list(addresses)
    hit = {s: None for a in wanted for s in sections if s[0] <= a < s[0] + s[1]}
    return [(re.sub(r"^.*/", "", f), n) for _, n, f in sorted(hit)]


RAM = (0x20000000, 0x22000000)     # the MPS2 boards' SSRAM2/3 and PSRAM


def data_references(f: Function) -> list[int]:
    """RAM addresses in f's literal pool (.word): the data it reads or writes (e.g. newlib's
    __errno and _impure_ptr)."""
    out = []
    for _, mnem, ops in f.insns:
        if mnem == ".word" and re.fullmatch(r"0x[0-9a-f]+", ops):
            a = int(ops, 16)
            if RAM[0] <= a < RAM[1]:
                out.append(a)
    return out


def library_of(origin: str) -> str:
    m = re.match(r"^(lib\w+?)(_nano)?\.a\(", origin)
    return m.group(1) if m else "project"
