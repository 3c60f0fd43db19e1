# CMakeLists.txt -- the example firmware and the PIL harness for the AN386 (QEMU mps2-an386), built
# with the generated controller's own CMake library (generated/c_f32). Configure with the toolchain
# file beside this one:
#   cmake -S firmware/cortex-m4 -B build/firmware/cmake \
#         -DCMAKE_TOOLCHAIN_FILE=firmware/cortex-m4/toolchain-arm-none-eabi.cmake \
#         -DPAM_EXAMPLE_YD_AMPLITUDE=... -DPAM_EXAMPLE_YD_OMEGA=... -DPAM_EXAMPLE_X1_0=... \
#         -DPAM_EXAMPLE_X2_0=... -DPAM_EXAMPLE_TS=...
# with the params file's reference amplitude [rad] and omega [rad/s], x1(0) [rad], x2(0) [rad/s]
# and ts [s]: the values python -m firmware build records in its report (or give them in CFLAGS).
#   cmake --build build/firmware/cmake
#   qemu-system-arm -M mps2-an386 -cpu cortex-m4 -semihosting-config enable=on,target=native \
#       -nographic -monitor none -serial none -kernel build/firmware/cmake/example.elf
# (python -m firmware build does the same with explicit commands and measures the result.)
cmake_minimum_required(VERSION 3.13)
project(pam_ftc_cortex_m4 LANGUAGES C)

set(PAM_FTC_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../../generated/c_f32" CACHE PATH
    "folder of the generated single-precision controller")
add_subdirectory(${PAM_FTC_DIR} pam_ftc)
# The controller needs no -fno-math-errno (its own sqrt is vsqrt.f32 on the M4F, under any flags);
# only warnings are added to what its CMakeLists.txt sets.
target_compile_options(pam_ftc PRIVATE -Wall -Wextra -Wdouble-promotion)

foreach(image example pil)
  if(image STREQUAL "example")
    set(main main_example.c)
  else()
    set(main pil_main.c)
  endif()
  add_executable(${image} startup.c ${main})
  if(image STREQUAL "example")
    foreach(v YD_AMPLITUDE YD_OMEGA X1_0 X2_0 TS)
      set(PAM_EXAMPLE_${v} "" CACHE STRING "example firmware: ${v} from the params file")
      if(NOT PAM_EXAMPLE_${v} STREQUAL "")
        target_compile_definitions(example PRIVATE PAM_EXAMPLE_${v}=${PAM_EXAMPLE_${v}}f)
      endif()
    endforeach()
  endif()
  set_target_properties(${image} PROPERTIES SUFFIX ".elf" C_STANDARD 99 C_EXTENSIONS OFF)
  target_compile_options(${image} PRIVATE -Wall -Wextra -fno-math-errno)
  target_link_libraries(${image} PRIVATE pam_ftc m)   # m: the example's cosf, sinf
  # the AN386 images link against newlib nano + semihosting (rdimon), with their own startup.c
  target_link_options(${image} PRIVATE --specs=nano.specs --specs=rdimon.specs -nostartfiles
                      -T${CMAKE_CURRENT_SOURCE_DIR}/an386.ld
                      -Wl,-Map=$<TARGET_FILE_DIR:${image}>/${image}.map -Wl,--gc-sections)
  set_target_properties(${image} PROPERTIES LINK_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/an386.ld)
endforeach()
