# CMakeLists.txt -- the example firmware and the PIL harness for the AN386 (QEMU mps2-an386), built
# with the generated controller's own CMake library (generated/c_f32). Configure with the toolchain
# file beside this one:
#   cmake -S firmware/cortex-m4 -B build/firmware/cmake \
#         -DCMAKE_TOOLCHAIN_FILE=firmware/cortex-m4/toolchain-arm-none-eabi.cmake
#   cmake --build build/firmware/cmake
#   qemu-system-arm -M mps2-an386 -cpu cortex-m4 -semihosting-config enable=on,target=native \
#       -nographic -monitor none -serial none -kernel build/firmware/cmake/example.elf
# (python -m firmware build does the same with explicit commands and measures the result.)
cmake_minimum_required(VERSION 3.13)
project(pam_ftc_cortex_m4 LANGUAGES C)

set(PAM_FTC_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../../generated/c_f32" CACHE PATH
    "folder of the generated single-precision controller")
add_subdirectory(${PAM_FTC_DIR} pam_ftc)
# -fno-math-errno: sqrtf becomes one vsqrt.f32.
target_compile_options(pam_ftc PRIVATE -fno-math-errno -Wall -Wextra -Wdouble-promotion)

foreach(image example pil)
  if(image STREQUAL "example")
    set(main main_example.c)
  else()
    set(main pil_main.c)
  endif()
  add_executable(${image} startup.c ${main})
  set_target_properties(${image} PROPERTIES SUFFIX ".elf" C_STANDARD 99 C_EXTENSIONS OFF)
  target_compile_options(${image} PRIVATE -Wall -Wextra -fno-math-errno)
  target_link_libraries(${image} PRIVATE pam_ftc m)
  target_link_options(${image} PRIVATE -T${CMAKE_CURRENT_SOURCE_DIR}/an386.ld
                      -Wl,-Map=$<TARGET_FILE_DIR:${image}>/${image}.map -Wl,--gc-sections)
  set_target_properties(${image} PROPERTIES LINK_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/an386.ld)
endforeach()
