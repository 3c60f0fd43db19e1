"""The target matrix as text: the console table of `python -m firmware build` and the Markdown table
of `python -m firmware table` (for firmware/README.md and the top README), both from the rows of
report.json's "matrix"."""
from __future__ import annotations

from . import stack

# (Markdown heading, console heading, row key or function of the row); units in the headings
COLUMNS = (
    ("configuration", "configuration", lambda r: r["label"]),
    ("text B", "text", "text_bytes"),
    ("data B", "data", "data_bytes"),
    ("bss B", "bss", "bss_bytes"),
    ("library text B", "lib text", "library_text_bytes"),
    ("library data B", "lib data", "library_data_bytes"),
    ("step stack B (painted)", "step (painted)",
     lambda r: f"{r['stack_step_bytes']} ({r['stack_step_painted_bytes']})"),
    ("caller frame B", "caller", "stack_caller_bytes"),
    ("exception frame B", "exc frame", "stack_exception_frame_bytes"),
    ("task stack B", "task", "stack_task_bytes"),
    ("task stack under FreeRTOS B", "FreeRTOS", "stack_task_freertos_bytes"),
    ("instructions/step median", "insn median", lambda r: _count(r["instructions_per_step_median"])),
    ("instructions/step max", "insn max", lambda r: _count(r["instructions_per_step_max"])),
    ("outputs differing from x86", "!= x86", "x86_differing_outputs"),
)


def _count(x: float) -> str:
    return f"{x:,.0f}" if x >= 1000 else f"{x:.1f}".rstrip("0").rstrip(".")


def cells(row: dict) -> list[str]:
    return [str(get(row) if callable(get) else (f"{row[get]:,}" if isinstance(row[get], int) else row[get]))
            for _, _, get in COLUMNS]


def libraries(row: dict) -> str:
    """What the step pulls in from the libraries, grouped by library: "libm: tanh, expm1, ..."."""
    by_lib: dict[str, list[str]] = {}
    for f in row["library_functions"]:
        by_lib.setdefault(f["library"], []).append(f["symbol"])
    return "; ".join(f"{lib}: {', '.join(names)}" for lib, names in by_lib.items()) or "none"


def notes(rows: list[dict]) -> list[str]:
    """The lines under the table: how the columns are measured, and what each row links in."""
    r0 = rows[0]
    resolution = ", ".join(f"{r['config']} {r['instructions_resolution']:g}" for r in rows)
    out = ["Controller flags: the core's (Cortex-M4F: -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 "
           "-mfloat-abi=hard; Cortex-M3: -mcpu=cortex-m3 -mthumb -mfloat-abi=soft), the row's -O, "
           "-std=c99 -ffp-contract=off -ffreestanding (no -fno-math-errno); newlib nano.",
           "Sizes: the controller object (arm-none-eabi-size); library text/data: the link map's sections "
           "holding every library function pam_ftc_step can reach, and the RAM their literal pools "
           "point at.",
           "Step stack: .su + call graph, library frames from their disassembly (an upper bound); in "
           "parentheses the high-water mark painted on QEMU over the closed loop and the single-step cases.",
           "Task stack: " + stack.NOTE + ".",
           f"Instructions: QEMU -icount, SysTick over each step of the params file's closed loop "
           f"({r0['instructions_steps']} steps), repeated reps times from a saved state (resolution "
           f"40/reps instructions: {resolution}); the call site (argument set-up and bl) included.",
           "Outputs differing from x86: bit patterns of v, s and the 7 estimates after every step of the "
           "closed loop and of about 6,000 single steps, against the same precision built with gcc on "
           "x86-64 (glibc's libm for the double build)."]
    out += [f"Libraries, {r['label']}: {libraries(r)}." for r in rows if r["library_functions"]]
    return out


def markdown(rows: list[dict]) -> str:
    head = [h for h, _, _ in COLUMNS]
    lines = ["| " + " | ".join(head) + " |",
             "| " + " | ".join(["---"] + ["---:"] * (len(head) - 1)) + " |"]
    lines += ["| " + " | ".join(cells(r)) + " |" for r in rows]
    return "\n".join(lines + [""] + [f"- {n}" for n in notes(rows)]) + "\n"


def console(rows: list[dict]) -> str:
    """Aligned columns: sizes and stack in bytes, instructions per step."""
    head = [h for _, h, _ in COLUMNS]
    body = [cells(r) for r in rows]
    widths = [max(len(h), *(len(b[i]) for b in body)) for i, h in enumerate(head)]
    fmt = [(str.ljust if i == 0 else str.rjust) for i in range(len(head))]
    lines = ["  ".join(f(h, w) for f, h, w in zip(fmt, head, widths))]
    lines += ["  ".join(f(c, w) for f, c, w in zip(fmt, b, widths)) for b in body]
    return "\n".join(lines)
