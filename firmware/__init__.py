"""Embedded target of the generated single-precision controller (generated/c_f32): a Cortex-M4F
cross build with size and stack figures, processor-in-the-loop on QEMU's mps2-an386, and a target
matrix of both builds (c_f32 and c) on the Cortex-M4F and the Cortex-M3 (mps2-an385).

    python -m firmware build [--out build/firmware]   # cross-compile, sizes, stack, the matrix -> report.json
    python -m firmware pil   [--out build/firmware]   # PIL on QEMU vs x86, bit for bit; icounts; FMA build
    python -m firmware table [--out build/firmware]   # the matrix as a Markdown table

C sources in firmware/cortex-m4/: startup.c (vector table, reset, fault handlers), an386.ld,
main_example.c (an example control loop), pil_main.c (the harness, also built natively),
toolchain-arm-none-eabi.cmake and CMakeLists.txt (the same build with CMake).
Needs: gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm gcc (Debian packages).
"""
from .tools import DEFAULT_OUT, DEFAULT_SOURCE, MissingTool, ToolError

__all__ = ["DEFAULT_OUT", "DEFAULT_SOURCE", "MissingTool", "ToolError"]
