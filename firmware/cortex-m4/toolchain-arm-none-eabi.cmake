# toolchain-arm-none-eabi.cmake -- CMake toolchain file for the Cortex-M4F (Arm GNU toolchain,
# Debian packages gcc-arm-none-eabi + libnewlib-arm-none-eabi).
#
#   cmake -S firmware/cortex-m4 -B build/firmware/cmake \
#         -DCMAKE_TOOLCHAIN_FILE=firmware/cortex-m4/toolchain-arm-none-eabi.cmake
#   cmake --build build/firmware/cmake
#
# Single-precision hardware FPU, hard-float ABI. -ffp-contract=off: never fuse a*b + c into an FMA
# (the M4 has VFMA), so the target rounds exactly the operations the x86 build rounds and results
# can be compared bit for bit.
set(CMAKE_SYSTEM_NAME Generic)
set(CMAKE_SYSTEM_PROCESSOR cortex-m4)

set(ARM_NONE_EABI_PREFIX "arm-none-eabi-" CACHE STRING "prefix of the cross tools")
set(CMAKE_C_COMPILER   ${ARM_NONE_EABI_PREFIX}gcc)
set(CMAKE_CXX_COMPILER ${ARM_NONE_EABI_PREFIX}g++)
set(CMAKE_ASM_COMPILER ${ARM_NONE_EABI_PREFIX}gcc)
set(CMAKE_AR           ${ARM_NONE_EABI_PREFIX}ar)
set(CMAKE_RANLIB       ${ARM_NONE_EABI_PREFIX}ranlib)
set(CMAKE_OBJCOPY      ${ARM_NONE_EABI_PREFIX}objcopy CACHE FILEPATH "objcopy")
set(CMAKE_SIZE         ${ARM_NONE_EABI_PREFIX}size CACHE FILEPATH "size")

# There is no OS to run a test executable on: try-compile static libraries only.
set(CMAKE_TRY_COMPILE_TARGET_TYPE STATIC_LIBRARY)

set(CORTEX_M4F_FLAGS "-mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard")
# The controller needs nothing else: its single build calls no libm function (its own sqrt is one
# vsqrt.f32 on this FPU), so -fno-math-errno is not needed.
set(CMAKE_C_FLAGS_INIT   "${CORTEX_M4F_FLAGS} -ffp-contract=off")
set(CMAKE_CXX_FLAGS_INIT "${CORTEX_M4F_FLAGS} -ffp-contract=off")
set(CMAKE_ASM_FLAGS_INIT "${CORTEX_M4F_FLAGS}")
# The Release flags are set as cache entries: a *_FLAGS_RELEASE_INIT would only be put in front of
# CMake's own "-O3 -DNDEBUG", and the last -O wins.
set(CMAKE_C_FLAGS_RELEASE "-O2" CACHE STRING "C flags of the Release build (the README's -O2)")
set(CMAKE_CXX_FLAGS_RELEASE "-O2" CACHE STRING "C++ flags of the Release build (the README's -O2)")
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "build type" FORCE)
endif()
# No specs are imposed on the user's executables: the AN386 images of firmware/cortex-m4/CMakeLists.txt
# add newlib nano + semihosting (rdimon) themselves. try_compile builds static libraries only, so the
# toolchain needs no startup files of its own.

# Find libraries and headers in the cross environment only, programs on the host.
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)
