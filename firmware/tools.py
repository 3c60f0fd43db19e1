"""The toolchain: finding the tools, the flags, compiling, linking, running QEMU."""
from __future__ import annotations

import os
import shutil
import subprocess
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SRC = Path(__file__).resolve().parent / "cortex-m4"
# the committed reference's (params/paper.toml) controller and output folder
DEFAULT_SOURCE = ROOT / "generated" / "c_f32" / "pam_ftc.c"
DEFAULT_OUT = ROOT / "build" / "firmware"

CPU_FLAGS = ("-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard")
# -ffp-contract=off: no a*b + c -> FMA contraction, so the M4 and x86 round the same operations.
OPT_FLAGS = ("-O2", "-std=c99", "-ffp-contract=off")
# The controller under test: strict warnings, per-function stack usage and call graph (no
# -fno-math-errno: the single build's sqrt is its own, one vsqrt.f32 on this FPU, under any flags).
CONTROLLER_FLAGS = ("-Wall", "-Wextra", "-Werror", "-Wdouble-promotion", "-fstack-usage",
                    "-fcallgraph-info=su")
HARNESS_FLAGS = ("-Wall", "-Wextra", "-Werror", "-fno-math-errno")
LINK_FLAGS = ("--specs=nano.specs", "--specs=rdimon.specs", "-nostartfiles")
NATIVE_FLAGS = ("-O2", "-std=c99", "-ffp-contract=off", "-Wall", "-Wextra", "-Werror")

QEMU_ARGS = ("-semihosting-config", "enable=on,target=native",
             "-nographic", "-monitor", "none", "-serial", "none")
# One instruction per virtual ns: SysTick (25 MHz) then ticks once per 40 instructions, exactly.
ICOUNT_ARGS = ("-icount", "shift=0,align=off,sleep=off")

# tool -> Debian package (what CI installs)
PACKAGES = {
    "arm-none-eabi-gcc": "gcc-arm-none-eabi",
    "arm-none-eabi-size": "binutils-arm-none-eabi",
    "arm-none-eabi-nm": "binutils-arm-none-eabi",
    "arm-none-eabi-objdump": "binutils-arm-none-eabi",
    "newlib (librdimon_nano.a, libm.a)": "libnewlib-arm-none-eabi",
    "qemu-system-arm": "qemu-system-arm",
    "gcc": "gcc",
}
CROSS = ("arm-none-eabi-gcc", "arm-none-eabi-size", "arm-none-eabi-nm", "arm-none-eabi-objdump")


@dataclass(frozen=True)
class Target:
    """A core, its code-generation flags and the QEMU board that runs it. Both MPS2 boards have the
    same memory map (an386.ld serves both) and a 25 MHz SysTick."""
    name: str                       # for reports: "Cortex-M4F"
    cpu_flags: tuple[str, ...]
    machine: str                    # qemu-system-arm -M
    cpu: str                        # qemu-system-arm -cpu
    fpu: bool                       # single-precision FPU registers in use (hard-float ABI)


M4F = Target("Cortex-M4F", CPU_FLAGS, "mps2-an386", "cortex-m4", True)
# Cortex-M3: no FPU, so float and double are both software (libgcc's __aeabi_f* / __aeabi_d*).
M3 = Target("Cortex-M3", ("-mcpu=cortex-m3", "-mthumb", "-mfloat-abi=soft"), "mps2-an385", "cortex-m3", False)


class MissingTool(Exception):
    """A tool is not installed; str() is the message including the apt-get command."""

    def __init__(self, missing: list[str]):
        self.missing = missing
        pkgs = sorted({PACKAGES[m] for m in missing})
        self.command = "sudo apt-get install -y " + " ".join(pkgs)
        super().__init__(f"missing: {', '.join(missing)}\ninstall with: {self.command}")


class ToolError(Exception):
    """A tool ran and failed (compile error, QEMU crash, ...)."""


def source_for(params) -> Path:
    """The single-precision controller generated from exactly this params file (generated/c_f32
    for the reference, build/<stem>/c_f32 for any other file)."""
    from codegen.emit import tree_for
    return tree_for(params) / "c_f32" / "pam_ftc.c"


def out_for(params) -> Path:
    """The default output folder: build/firmware for the reference, build/<stem>/firmware otherwise."""
    from derivation.cli import default_out
    return default_out(params, DEFAULT_OUT, "firmware")


def c_float(x: float) -> str:
    """A float literal that reads back as float(x) rounded to single precision."""
    return f"{float(x)!r}f"


def example_defines(params) -> tuple[str, ...]:
    """The scenario of main_example.c, from the params file: the reference y_d = A cos(omega t),
    the stub joint's start and the sample period (checked there against pam_ftc_gains_default)."""
    values = {"PAM_EXAMPLE_YD_AMPLITUDE": params.reference.amplitude,
              "PAM_EXAMPLE_YD_OMEGA": params.reference.omega,
              "PAM_EXAMPLE_X1_0": params.initial.x1, "PAM_EXAMPLE_X2_0": params.initial.x2,
              "PAM_EXAMPLE_TS": params.simulation.ts}
    return tuple(f"-D{k}={c_float(v)}" for k, v in values.items()) + (f"-DEXAMPLE_SAMPLES={example_samples(params)}u",)


EXAMPLE_SAMPLES_MAX, EXAMPLE_SECONDS = 500, 5.0


def example_samples(params) -> int:
    """Samples the example runs on the emulator (in real time): at most 500, and at most about
    EXAMPLE_SECONDS of wall time for a long sample period."""
    return max(1, min(EXAMPLE_SAMPLES_MAX, int(EXAMPLE_SECONDS / params.simulation.ts)))


def _newlib_present() -> bool:
    try:
        out = subprocess.run(["arm-none-eabi-gcc", *CPU_FLAGS, "-print-file-name=librdimon_nano.a"],
                             capture_output=True, text=True, timeout=30).stdout.strip()
    except OSError:
        return False
    return os.path.isabs(out) and os.path.exists(out)


def require(*, cross: bool = True, qemu: bool = False, native: bool = False) -> None:
    """Raise MissingTool listing every missing tool of the requested groups."""
    missing = []
    if cross:
        missing += [t for t in CROSS if shutil.which(t) is None]
        if "arm-none-eabi-gcc" in missing or not _newlib_present():
            missing.append("newlib (librdimon_nano.a, libm.a)")
    if qemu and shutil.which("qemu-system-arm") is None:
        missing.append("qemu-system-arm")
    if native and shutil.which("gcc") is None:
        missing.append("gcc")
    if missing:
        raise MissingTool(missing)


def run(cmd: list[str], *, cwd: Path | None = None, timeout: float = 120) -> subprocess.CompletedProcess:
    """Run a tool; ToolError with its output if it fails."""
    p = subprocess.run([str(c) for c in cmd], cwd=cwd, capture_output=True, text=True, timeout=timeout)
    if p.returncode != 0:
        raise ToolError(f"command failed (exit {p.returncode}): {' '.join(map(str, cmd))}\n"
                        f"{p.stdout}{p.stderr}")
    return p


@dataclass
class Build:
    """Compiled objects and linked images of one build directory."""
    out: Path
    source: Path                 # the controller's .c (its header beside it)
    commands: dict = field(default_factory=dict)   # object name -> its compile command
    target: Target = M4F
    opt: tuple[str, ...] = OPT_FLAGS     # -O, -std, -ffp-contract of every object unless cc says

    @property
    def obj(self) -> Path:
        return self.out / "obj"

    def cc(self, src: Path, flags: tuple[str, ...], name: str | None = None,
           opt: tuple[str, ...] | None = None) -> Path:
        """Cross-compile one C file into obj/ (opt: instead of the build's -O/-std/-ffp-contract
        flags); returns the object's path."""
        self.obj.mkdir(parents=True, exist_ok=True)
        o = self.obj / ((name or src.stem) + ".o")
        # -fstack-usage / -fcallgraph-info name their .su / .ci after the object (-o), in obj/.
        cmd = ["arm-none-eabi-gcc", *self.target.cpu_flags, *(self.opt if opt is None else opt),
               *flags, f"-I{self.source.parent}",
               f"-I{SRC}", "-c", src, "-o", o]
        self.commands[o.stem] = " ".join(map(str, cmd))
        run(cmd, cwd=self.obj)
        return o

    def controller(self) -> Path:
        return self.cc(self.source, CONTROLLER_FLAGS, "pam_ftc")

    def startup(self) -> Path:
        return self.cc(SRC / "startup.c", ("-Wall", "-Wextra", "-Werror"), "startup")

    def link(self, name: str, objs: list[Path]) -> Path:
        """Link an ELF for the AN386 (newlib nano + rdimon, our startup and linker script)."""
        elf = self.out / f"{name}.elf"
        run(["arm-none-eabi-gcc", *self.target.cpu_flags, *LINK_FLAGS, "-T", SRC / "an386.ld",
             f"-Wl,-Map={self.out / (name + '.map')}", "-Wl,--gc-sections", *objs, "-lm", "-o", elf])
        return elf

    def native_pil(self, name: str = "pil_x86") -> Path:
        """pil_main.c + the controller built for the host (x86-64) with gcc."""
        exe = self.out / name
        self.out.mkdir(parents=True, exist_ok=True)
        run(["gcc", *NATIVE_FLAGS, f"-I{self.source.parent}", SRC / "pil_main.c", self.source,
             "-lm", "-o", exe])
        return exe


def compile_commands() -> dict:
    """The flags, for the report."""
    return {"cpu": list(CPU_FLAGS), "opt": list(OPT_FLAGS), "controller": list(CONTROLLER_FLAGS),
            "harness": list(HARNESS_FLAGS), "link": list(LINK_FLAGS), "native": list(NATIVE_FLAGS)}


def qemu_command(elf: Path, icount: bool = True, extra: tuple[str, ...] = (),
                 target: Target = M4F) -> list[str]:
    return ["qemu-system-arm", "-M", target.machine, "-cpu", target.cpu, *QEMU_ARGS,
            *(ICOUNT_ARGS if icount else ()), *extra, "-kernel", str(elf)]


def qemu(elf: Path, cwd: Path, timeout: float, icount: bool = True,
         extra: tuple[str, ...] = (), target: Target = M4F) -> subprocess.CompletedProcess:
    """Run an ELF on the target's QEMU board (mps2-an386 for the M4F) with semihosting file I/O on
    cwd; returns the finished process (its exit status is the program's). ToolError on timeout."""
    cmd = qemu_command(elf, icount, extra, target)
    try:
        return subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired as e:
        def s(x):
            return x.decode(errors="replace") if isinstance(x, bytes) else (x or "")
        raise ToolError(f"QEMU did not finish within {timeout:g} s: {' '.join(cmd)} (cwd {cwd})\n"
                        f"{s(e.stdout)}{s(e.stderr)}") from None
