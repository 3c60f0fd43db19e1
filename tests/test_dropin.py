"""The generated C as a firmware engineer meets it: their flags, their linker, their dialect.

- The single build links with no libm under any flags (-ffreestanding, gnu17 without
  -fno-math-errno, -O0/-Os/-O2; x86 and Cortex-M3 soft float, M4F hard and softfp), with the same bits.
- The double build needs exactly the libm functions its header names.
- The README's example compiles with the README's strict flags for both builds.
- Two prefixed controllers in both precisions link into one program, with the reference's bits.
- The README's CMake route cross-links with the toolchain file, for both builds.
"""
from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

from codegen.layout import FUNCTIONS
from test_codegen_c import BUILDS, CXX_STRICT, GENERATED, STRICT, nm_symbols, run, undefined

ROOT = Path(__file__).resolve().parent.parent
TOOLCHAIN = ROOT / "firmware" / "cortex-m4" / "toolchain-arm-none-eabi.cmake"
# The flags of a typical RTOS demo Makefile (FIELD-NOTES): no -std (gnu17), no -fno-math-errno.
PROJECT = ["-ffreestanding", "-Wall", "-Wextra", "-Wshadow", "-ffunction-sections", "-fdata-sections",
           "-ffp-contract=off", "-Werror"]
ARM_TARGETS = {"m3-soft": ["-mcpu=cortex-m3", "-mthumb"],
               "m4f-hard": ["-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard"],
               "m4f-softfp": ["-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16", "-mfloat-abi=softfp"]}
OPTS = ["-O0", "-Os", "-O2"]

# A driver for bit comparisons: a fixed closed-loop-like sequence of steps, outputs and estimates in hex.
DRIVER = r"""
#include <stdio.h>
#include <string.h>
#include "pam_ftc.h"
int main(void)
{
    pam_ftc_gains g;
    pam_ftc_state st;
    pam_ftc_input in;
    pam_ftc_output out;
    int k, i;
    pam_ftc_gains_default(&g);
    if (pam_ftc_init(&st, &g) != PAM_FTC_OK) {
        return 3;
    }
    for (k = 0; k < 3000; ++k) {
        unsigned char b[sizeof(pam_ftc_real) * 9];
        pam_ftc_real r[9];
        pam_ftc_real t = (pam_ftc_real)k * g.ts;
        in.x1 = (pam_ftc_real)(0.5f * (float)k / 3000.0f) - (pam_ftc_real)1;
        in.x2 = (pam_ftc_real)0.25 * (pam_ftc_real)(k % 7) - (pam_ftc_real)0.75;
        in.yd = t - (pam_ftc_real)1;
        in.yd_dot = (pam_ftc_real)1;
        in.yd_ddot = (pam_ftc_real)0;
        printf("%d", pam_ftc_step(&st, &in, &out));
        r[0] = out.v;
        r[1] = out.s;
        for (i = 0; i < 3; ++i) r[2 + i] = st.p_hat[i];
        for (i = 0; i < 4; ++i) r[5 + i] = st.g_hat[i];
        memcpy(b, r, sizeof b);
        for (i = 0; i < (int)sizeof b; ++i) printf("%02x", b[i]);
        printf("\n");
    }
    return 0;
}
"""


def _obj(cc: str, src: Path, out: Path, flags: list[str]) -> Path:
    run([cc, *flags, "-I", src.parent, "-c", src, "-o", out])
    return out


@pytest.mark.parametrize("flags", [["-ffreestanding"], ["-fno-builtin"], [], ["-std=c99", "-fno-math-errno"]],
                         ids=["freestanding", "no-builtin", "gnu17", "c99-no-errno"])
@pytest.mark.parametrize("opt", OPTS)
@pytest.mark.parametrize("cc", ["gcc", "clang"])
def test_single_build_needs_no_libm_on_x86(cc, opt, flags, tmp_path):
    obj = _obj(cc, GENERATED / "c_f32" / "pam_ftc.c", tmp_path / "f.o", [*flags, opt, "-ffp-contract=off"])
    assert undefined(obj) == set(), f"{cc} {opt} {flags}: undefined {sorted(undefined(obj))}"


@pytest.mark.parametrize("opt", OPTS)
@pytest.mark.parametrize("target", sorted(ARM_TARGETS))
def test_single_build_links_without_libm_on_cortex_m(target, opt, tmp_path):
    """The firmware project's own flags and linker (nano + nosys specs, --gc-sections), no -lm."""
    src = GENERATED / "c_f32" / "pam_ftc.c"
    flags = [*ARM_TARGETS[target], *PROJECT, opt]
    obj = _obj("arm-none-eabi-gcc", src, tmp_path / "f.o", flags)
    # only libgcc's soft-float runtime (__aeabi_fadd, ...: the compiler's own, linked always) may be left
    und = {x for x in undefined(obj) if not x.startswith("__aeabi_")}
    assert und == set(), f"{target} {opt}: undefined {sorted(und)}"
    assert (target == "m3-soft") or not undefined(obj) - {"__aeabi_d2f"}
    main = tmp_path / "main.c"
    main.write_text('#include "pam_ftc.h"\nint main(void);\nint main(void)\n{\n    pam_ftc_gains g;\n'
                    '    pam_ftc_state st;\n    pam_ftc_input in = {0};\n    pam_ftc_output out;\n'
                    '    pam_ftc_gains_default(&g);\n    (void)pam_ftc_init(&st, &g);\n'
                    '    return pam_ftc_step(&st, &in, &out);\n}\n')
    elf = tmp_path / "app.elf"
    run(["arm-none-eabi-gcc", *flags, "-I", src.parent, main, src, "--specs=nano.specs", "--specs=nosys.specs",
         "-Wl,--gc-sections", "-o", elf])
    assert elf.is_file()
    if target == "m4f-hard" and opt != "-O0":
        dis = run(["arm-none-eabi-objdump", "-d", obj]).stdout
        assert "vsqrt.f32" in dis and not re.search(r"\bbl\s+\S*<sqrtf>", dis)


def _bits(tmp_path: Path, build: str, flags: list[str], tag: str) -> str:
    drv = tmp_path / "driver.c"
    drv.write_text(DRIVER)
    exe = tmp_path / f"drv_{tag}"
    run(["gcc", *flags, "-I", GENERATED / build, drv, GENERATED / build / "pam_ftc.c", "-o", exe, "-lm"])
    return run([exe]).stdout


def test_single_build_bits_do_not_depend_on_flags(tmp_path):
    """-ffreestanding, -O0, -Os, gnu17 and the portable sqrt/|x| give the reference build's bits."""
    ref = _bits(tmp_path, "c_f32", ["-std=c99", "-O2", "-ffp-contract=off"], "ref")
    assert ref.count("\n") == 3000 and ref.startswith("0")
    for tag, flags in {"freestanding-Os": ["-ffreestanding", "-Os"], "O0": ["-O0"],
                       "gnu17-O2": ["-O2"], "portable": ["-O2", "-DPAM_FTC_PORTABLE_MATH"],
                       "portable-O0": ["-O0", "-DPAM_FTC_PORTABLE_MATH"]}.items():
        assert _bits(tmp_path, "c_f32", [*flags, "-ffp-contract=off"], tag) == ref, tag


def test_double_build_needs_exactly_the_libm_it_states(tmp_path):
    header = (GENERATED / "c" / "pam_ftc.h").read_text()
    stated = re.search(r"Links with libm: ([a-z0-9, ]+) \(-lm", header)
    assert stated, "the double header does not say what it needs from libm"
    names = {x.strip() for x in stated.group(1).split(",")}
    # -fno-builtin: every libm function is a call (without it GCC inlines fabs, and more under -fno-math-errno)
    obj = _obj("gcc", GENERATED / "c" / "pam_ftc.c", tmp_path / "d.o", ["-std=c99", "-O2", "-fno-builtin",
                                                                        "-ffp-contract=off"])
    assert undefined(obj) == names
    cmake = (GENERATED / "c" / "CMakeLists.txt").read_text()
    assert "target_link_libraries(pam_ftc PUBLIC m)" in cmake and "CROSSCOMPILING" not in cmake


def readme_example() -> str:
    text = (ROOT / "README.md").read_text()
    section = text[text.index("## The firmware C"):]
    m = re.search(r"```c\n(.*?)```", section, re.S)
    assert m, "no C example in the README's 'The firmware C'"
    return m.group(1)


@pytest.mark.parametrize("build", BUILDS)
def test_readme_example_compiles_strict(build, tmp_path):
    ex = tmp_path / "example.c"
    ex.write_text(readme_example())
    run(["gcc", *STRICT, "-O2", "-I", GENERATED / build, "-c", ex, "-o", tmp_path / "ex.o"])
    run(["clang", *STRICT, "-O2", "-I", GENERATED / build, "-c", ex, "-o", tmp_path / "ex_clang.o"])
    run(["g++", *CXX_STRICT, "-I", GENERATED / build, "-c", ex, "-o", tmp_path / "ex_cxx.o"])
    # and it links and runs against the build, with the user's dac_write recording the two voltages
    main = tmp_path / "main.c"
    main.write_text(README_EXAMPLE_MAIN)
    exe = tmp_path / "ex"
    run(["gcc", *STRICT, "-I", GENERATED / build, main, ex, GENERATED / build / "pam_ftc.c", "-o", exe, "-lm"])
    assert subprocess.run([str(exe)]).returncode == 0


# The README example's caller: its external dac_write records each channel's voltage. x1 = 1 above
# yd = 0 gives s > 0, so v < 0: muscle 1's valve (channel 0) below u0, muscle 2's above, both in range.
README_EXAMPLE_MAIN = r"""#include "pam_ftc.h"
void dac_write(int channel, pam_ftc_real volts);
void controller_setup(void);
void controller_tick(pam_ftc_real theta, pam_ftc_real theta_dot, pam_ftc_real yd, pam_ftc_real yd_dot,
                     pam_ftc_real yd_ddot);
static pam_ftc_real dac[2];
static int writes;
void dac_write(int channel, pam_ftc_real volts)
{
    if ((channel == 0) || (channel == 1)) {
        dac[channel] = volts;
    }
    ++writes;
}
int main(void)
{
    controller_setup();
    controller_tick(1, 0, 0, 0, 0);
    return ((writes == 2) && (dac[0] < PAM_FTC_U0) && (dac[1] > PAM_FTC_U0) && (dac[0] >= PAM_FTC_U_L_MIN)
            && (dac[1] <= PAM_FTC_U_L_MAX)) ? 0 : 1;
}
"""


def _prefixed(tmp_path: Path, prefix: str, params: str) -> Path:
    out = tmp_path / prefix
    res = subprocess.run([str(ROOT / ".venv" / "bin" / "python"), "-m", "codegen", "--params", params,
                          "--prefix", prefix, "--out", str(out)], cwd=ROOT, capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    return out


def test_two_prefixes_both_precisions_in_one_program(tmp_path):
    knee = _prefixed(tmp_path, "knee", "params/paper.toml")
    elbow = _prefixed(tmp_path, "elbow", "params/festo-dmsp20-elbow.toml")
    names = {"knee": knee / "c", "knee_f32": knee / "c_f32", "elbow": elbow / "c", "elbow_f32": elbow / "c_f32"}
    for name, folder in names.items():
        assert sorted(p.name for p in folder.iterdir()) == sorted(["CMakeLists.txt", "DEVIATIONS.md", f"{name}.c",
                                                                   f"{name}.h"])
        text = (folder / f"{name}.h").read_text() + (folder / f"{name}.c").read_text()
        assert not re.search(r"\bpam_ftc|PAM_FTC", text), name
        assert f"#ifndef {name.upper()}_H" in text and f"add_library({name} STATIC {name}.c)" in \
            (folder / "CMakeLists.txt").read_text()
    main = tmp_path / "both.c"
    body = "".join(f'#include "{n}.h"\n' for n in names) + "#include <stdio.h>\n#include <string.h>\nint main(void)\n{\n"
    for n in names:
        body += (f"    {{\n        {n}_gains g;\n        {n}_state st;\n        {n}_input in;\n        {n}_output out;\n"
                 f"        memset(&in, 0, sizeof in);\n        in.x1 = ({n}_real)0.5;\n        {n}_gains_default(&g);\n"
                 f"        if ({n}_init(&st, &g) != {n.upper()}_OK || {n}_step(&st, &in, &out) != {n.upper()}_OK) return 1;\n"
                 f'        printf("{n} %a %a %s\\n", (double)out.v, (double)out.s, {n.upper()}_PRECISION);\n    }}\n')
    main.write_text(body + "    return 0;\n}\n")
    exe = tmp_path / "both"
    run(["gcc", *STRICT, "-Wno-double-promotion", *[x for f in names.values() for x in ("-I", f)], main,
         *[f / f"{n}.c" for n, f in names.items()], "-o", exe, "-lm"])
    # every function of the API, under each build's name
    assert {f"{n}{f.removeprefix('pam_ftc')}" for n in names for f in FUNCTIONS} <= {s for _, s in nm_symbols(exe)}
    got = dict(line.split(" ", 1) for line in run([exe]).stdout.splitlines())
    assert set(got) == set(names)
    assert got["knee"].endswith("double") and got["knee_f32"].endswith("single")
    # the prefixed paper build has the reference's bits
    ref = tmp_path / "ref.c"
    ref.write_text('#include "pam_ftc.h"\n#include <stdio.h>\n#include <string.h>\nint main(void)\n{\n'
                   '    pam_ftc_gains g;\n    pam_ftc_state st;\n    pam_ftc_input in;\n    pam_ftc_output out;\n'
                   '    memset(&in, 0, sizeof in);\n    in.x1 = (pam_ftc_real)0.5;\n    pam_ftc_gains_default(&g);\n'
                   '    (void)pam_ftc_init(&st, &g);\n    (void)pam_ftc_step(&st, &in, &out);\n'
                   '    printf("%a %a %s\\n", (double)out.v, (double)out.s, PAM_FTC_PRECISION);\n    return 0;\n}\n')
    for build, name in (("c", "knee"), ("c_f32", "knee_f32")):
        exe_ref = tmp_path / f"ref_{build}"
        run(["gcc", "-std=c99", "-ffp-contract=off", "-I", GENERATED / build, ref, GENERATED / build / "pam_ftc.c",
             "-o", exe_ref, "-lm"])
        assert run([exe_ref]).stdout.strip() == got[name].strip()


@pytest.mark.parametrize("build", BUILDS)
def test_readme_cmake_route_cross_links(build, tmp_path):
    """add_subdirectory + target_link_libraries with the toolchain file: the user's own executable links
    (its own specs; the toolchain imposes none), the double build pulling libm through the target."""
    proj = tmp_path / "proj"
    proj.mkdir()
    (proj / "main.c").write_text('#include "pam_ftc.h"\nint main(void);\nint main(void)\n{\n    pam_ftc_gains g;\n'
                                 '    pam_ftc_state st;\n    pam_ftc_input in = {0};\n    pam_ftc_output out;\n'
                                 '    pam_ftc_gains_default(&g);\n    (void)pam_ftc_init(&st, &g);\n'
                                 '    return pam_ftc_step(&st, &in, &out);\n}\n')
    (proj / "CMakeLists.txt").write_text(
        "cmake_minimum_required(VERSION 3.13)\nproject(app C)\n"
        f"add_subdirectory({(GENERATED / build).as_posix()} pam_ftc)\n"
        "add_executable(app main.c)\ntarget_link_libraries(app PRIVATE pam_ftc)\n"
        "target_link_options(app PRIVATE --specs=nano.specs --specs=nosys.specs)\n")
    bdir = tmp_path / "b"
    run(["cmake", "-S", proj, "-B", bdir, f"-DCMAKE_TOOLCHAIN_FILE={TOOLCHAIN}"])
    res = run(["cmake", "--build", bdir, "--verbose"])
    assert (bdir / "app").is_file()
    compile_lines = [x for x in res.stdout.splitlines() if "pam_ftc.c" in x and " -c " in x]
    assert compile_lines and all("-ffp-contract=off" in x and "-O3" not in x for x in compile_lines)
    names = {name for _, name in nm_symbols(bdir / "app")}
    assert {"pam_ftc_step", "pam_ftc_set_gains"} <= names


def test_contraction_flag_stated_first_and_carried_by_cmake():
    for build in BUILDS:
        for name in ("pam_ftc.h", "pam_ftc.c"):
            head = "\n".join((GENERATED / build / name).read_text().splitlines()[:6])
            assert "-ffp-contract=off" in head, (build, name)
        cmake = (GENERATED / build / "CMakeLists.txt").read_text()
        assert "target_compile_options(pam_ftc PRIVATE $<$<C_COMPILER_ID:GNU,Clang>:-ffp-contract=off>)" in cmake


@pytest.mark.parametrize("argv, says", [(["--prefix", "Knee"], "--prefix 'Knee': must be"),
                                        (["--prefix", "knee_"], "must be"), (["--prefix", "a__b"], "must be"),
                                        (["--prefix", "x" * 29], "at most 28"),
                                        (["--prefix", "knee", "--out", "generated"], "unprefixed reference")])
def test_prefix_refusals(argv, says, tmp_path):
    before = {p: p.read_bytes() for p in sorted((GENERATED / "c").iterdir())}
    res = subprocess.run([str(ROOT / ".venv" / "bin" / "python"), "-m", "codegen", *argv], cwd=ROOT,
                         capture_output=True, text=True)
    assert res.returncode == 2 and says in res.stderr and len(res.stderr.strip().splitlines()) == 1, res.stderr
    assert "Traceback" not in res.stderr
    assert {p: p.read_bytes() for p in sorted((GENERATED / "c").iterdir())} == before
