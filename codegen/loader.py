"""Compile generated C into a shared library under build/ and call it from Python (ctypes).

The ctypes structures are built from codegen/layout.py, the same lists the templates render,
so Python and C agree on every member by construction. Libraries are cached by a hash of the
source and the flags; a changed source compiles anew.
"""
from __future__ import annotations

import ctypes
import hashlib
import os
import re
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from .layout import GAINS, INPUT, OUTPUT, STATE

ROOT = Path(__file__).resolve().parent.parent
BUILD = ROOT / "build" / "lib"
CFLAGS = ["-std=c99", "-O2", "-ffp-contract=off", "-fPIC", "-shared"]
STATUS = {0: "PAM_FTC_OK", 1: "PAM_FTC_ERR_ARG", 2: "PAM_FTC_ERR_GAINS", 3: "PAM_FTC_ERR_INPUT",
          4: "PAM_FTC_ERR_STATE", 5: "PAM_FTC_ERR_RANGE"}


def _struct(name: str, members, real, extra=()) -> type[ctypes.Structure]:
    fields = [(m.name, real if m.size == 1 else real * m.size) for m in members] + list(extra)
    return type(name, (ctypes.Structure,), {"_fields_": fields})


def header_macro(header: str, name: str) -> int:
    """An integer macro of a generated header, e.g. PAM_FTC_N_K."""
    m = re.search(rf"^#define {name} (0x[0-9A-Fa-f]+|\d+)u?\b", header, re.M)
    if m is None:
        raise ValueError(f"{name} is not defined in the header")
    return int(m.group(1), 0)


def compile_shared(src_dir: Path, build_dir: Path = BUILD, extra_flags: tuple[str, ...] = (),
                   extra_sources: tuple[Path, ...] = ()) -> Path:
    """gcc the folder's pam_ftc.c (+ extra sources) into a shared library; returns its path.

    Cached by content; concurrent callers (e.g. Dask workers) each write a private temporary file
    and rename it into place, so they never see a half-written library."""
    cc = shutil.which("gcc") or shutil.which("cc")
    if cc is None:
        raise RuntimeError("no C compiler (gcc) on PATH: install it, e.g. `apt-get install gcc`")
    src = Path(src_dir) / "pam_ftc.c"
    flags = [*CFLAGS, *extra_flags]
    sources = [src, *map(Path, extra_sources)]
    key = hashlib.sha256(b"".join(p.read_bytes() for p in sources) + (Path(src_dir) / "pam_ftc.h").read_bytes()
                         + " ".join(flags).encode()).hexdigest()[:16]
    lib = Path(build_dir) / f"pam_ftc_{key}.so"
    if not lib.exists():
        lib.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=lib.stem, suffix=".so", dir=lib.parent)
        os.close(fd)
        try:
            subprocess.run([cc, *flags, "-I", str(src_dir), *map(str, sources), "-o", tmp, "-lm"], check=True,
                           capture_output=True, text=True)
            os.replace(tmp, lib)
        finally:
            if os.path.exists(tmp):
                os.unlink(tmp)
    return lib


class CController:
    """The generated C controller of one build folder (generated/c or generated/c_f32)."""

    def __init__(self, src_dir: Path, build_dir: Path = BUILD, extra_flags: tuple[str, ...] = (),
                 extra_sources: tuple[Path, ...] = ()):
        header = (Path(src_dir) / "pam_ftc.h").read_text()
        self.single = "typedef float pam_ftc_real;" in header
        self.real = ctypes.c_float if self.single else ctypes.c_double
        self.dtype = np.float32 if self.single else np.float64
        self.Gains = _struct("pam_ftc_gains", GAINS, self.real)
        self.n_k = header_macro(header, "PAM_FTC_N_K")
        self.State = _struct("pam_ftc_state", STATE, self.real,
                             [("k", self.real * self.n_k), ("ready", ctypes.c_uint32)])
        self.Input = _struct("pam_ftc_input", INPUT, self.real)
        self.Output = _struct("pam_ftc_output", OUTPUT, self.real)
        self.lib = ctypes.CDLL(str(compile_shared(src_dir, build_dir, extra_flags, extra_sources)))
        P = ctypes.POINTER
        self.lib.pam_ftc_gains_default.argtypes = [P(self.Gains)]
        self.lib.pam_ftc_gains_default.restype = None
        self.lib.pam_ftc_init.argtypes = [P(self.State), P(self.Gains)]
        self.lib.pam_ftc_set_gains.argtypes = [P(self.State), P(self.Gains)]
        self.lib.pam_ftc_step.argtypes = [P(self.State), P(self.Input), P(self.Output)]
        self.lib.pam_ftc_valve_voltages.argtypes = [P(self.Output), P(self.real), P(self.real)]

    def gains_default(self):
        g = self.Gains()
        self.lib.pam_ftc_gains_default(ctypes.byref(g))
        return g

    def gains(self, **values: float):
        """Default gains with some members replaced."""
        g = self.gains_default()
        for k, v in values.items():
            setattr(g, k, v)
        return g

    def init(self, gains=None):
        st = self.State()
        rc = self.lib.pam_ftc_init(ctypes.byref(st), ctypes.byref(gains if gains is not None else self.gains_default()))
        return rc, st

    def set_gains(self, state, gains) -> int:
        """pam_ftc_set_gains: validate ``gains`` and store their constants in ``state`` (estimates kept)."""
        return self.lib.pam_ftc_set_gains(ctypes.byref(state), ctypes.byref(gains))

    def step(self, state, inp):
        """One pam_ftc_step with the gains last set in ``state``, advanced in place. Returns (status, Output)."""
        out = self.Output()
        rc = self.lib.pam_ftc_step(ctypes.byref(state), ctypes.byref(inp), ctypes.byref(out))
        return rc, out

    def valve_voltages(self, out_v: float) -> tuple[int, float, float]:
        """pam_ftc_valve_voltages for a command v: (status, u_l1, u_l2) of eqs (2)-(3), each limited to the
        valve's range; on an error the function writes nothing and both are NaN."""
        out = self.Output(v=out_v)
        u_l1, u_l2 = self.real(float("nan")), self.real(float("nan"))
        rc = self.lib.pam_ftc_valve_voltages(ctypes.byref(out), ctypes.byref(u_l1), ctypes.byref(u_l2))
        return rc, u_l1.value, u_l2.value

    def state_for(self, gains, p_hat, g_hat):
        """A state holding ``gains`` (if valid; else one no step accepts: PAM_FTC_ERR_GAINS) and these estimates."""
        st = self.State()
        self.set_gains(st, gains)
        st.p_hat[:] = list(p_hat)
        st.g_hat[:] = list(g_hat)
        return st

    def step_vector(self, z: np.ndarray) -> tuple[int, np.ndarray]:
        """Step from one flat vector in layout.STEP_INPUTS order (gains set first); returns (status, flat
        STEP_OUTPUTS)."""
        z = np.asarray(z, dtype=np.float64)
        inp = self.Input(*z[:5])
        st = self.state_for(self.Gains(*z[12:20]), z[5:8], z[8:12])
        rc, out = self.step(st, inp)
        return rc, np.array([out.v, out.s, *st.p_hat, *st.g_hat], dtype=np.float64)
