"""The stack a control task needs: pam_ftc_step's worst case, its caller's frame, and what the core
(and an RTOS) push onto the same stack when an interrupt arrives during the step.

Assumption: the control loop runs as a task on the process stack (PSP), as under any RTOS; the
interrupt handlers then run on the main stack (MSP), so one exception frame lands on the task's
stack however deeply interrupts nest. A bare-metal loop on the MSP also needs the handlers' own
frames (and those of every nesting level) on top.
"""
from __future__ import annotations

# Exception entry stacks r0-r3, r12, lr, pc, xPSR: 8 words.
BASIC_FRAME = 32
# With an FPU, a context that has used it (CONTROL.FPCA = 1) gets the extended frame: the basic
# frame plus s0-s15, FPSCR and a reserved word, 26 words, reserved even under lazy stacking. A
# hard-float build always has FPCA set while it runs (its arguments travel in s/d registers).
EXTENDED_FRAME = 104
# CCR.STKALIGN (the reset default on the M4 and on the M3 from r2p0): the frame starts on an 8-byte
# boundary, so the core may first skip one word.
ALIGN_PAD = 4
# FreeRTOS's context switch (PendSV) then saves the rest of the task's registers on its stack:
# port ARM_CM3 r4-r11 (8 words); port ARM_CM4F r4-r11 and r14 (9 words) and, for a task that has
# used the FPU, s16-s31 (16 words).
FREERTOS_SAVE_NOFPU = 32
FREERTOS_SAVE_FPU = 36 + 64


def exception_frame(fpu: bool) -> int:
    """Bytes the core pushes onto the interrupted task's stack, alignment padding included."""
    return (EXTENDED_FRAME if fpu else BASIC_FRAME) + ALIGN_PAD


def freertos_save(fpu: bool) -> int:
    """Bytes FreeRTOS's PendSV handler adds to them when it switches the task out."""
    return FREERTOS_SAVE_FPU if fpu else FREERTOS_SAVE_NOFPU


def task_stack(step: int, caller: int, fpu: bool) -> dict:
    """The figures of one configuration, bytes: the step's worst case (below its caller's stack
    pointer), the caller's frame, the exception frame, their sum, and that sum under FreeRTOS."""
    exc = exception_frame(fpu)
    task = step + caller + exc
    return {"stack_step_bytes": step, "stack_caller_bytes": caller,
            "stack_exception_frame_bytes": exc, "stack_task_bytes": task,
            "stack_task_freertos_bytes": task + freertos_save(fpu)}


NOTE = (f"stack_task_bytes = stack_step_bytes (pam_ftc_step's worst case: .su + call graph, library "
        f"frames from their disassembly) + stack_caller_bytes (main_example.c's main, its .su frame, "
        f"built with the row's flags) + stack_exception_frame_bytes ({BASIC_FRAME} B basic frame, "
        f"{EXTENDED_FRAME} B extended frame with the FPU in use, + {ALIGN_PAD} B alignment padding), "
        f"for a task on the process stack (handlers on the main stack); "
        f"stack_task_freertos_bytes adds FreeRTOS's context save ({FREERTOS_SAVE_NOFPU} B r4-r11 on "
        f"ARM_CM3, {FREERTOS_SAVE_FPU} B r4-r11, r14, s16-s31 on ARM_CM4F)")
