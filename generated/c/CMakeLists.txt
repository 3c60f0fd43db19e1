# CMakeLists.txt -- GENERATED FILE, DO NOT EDIT. Regenerate with `make regenerate`.
# Generator: pam-ftc codegen 0.1.0, template CMakeLists.txt.j2; CasADi 3.8.2
# Params: paper.toml, SHA-256 9cf111c2594f9e5d13a4f01332d02fc58595498ce42be8b5908ff228828c5a90
# Variant: regressor "paper", discretization "euler", double precision
#
# Static library target `pam_ftc`; in a firmware project: add_subdirectory(path/to/this/folder)
# and target_link_libraries(your_target PRIVATE pam_ftc).
cmake_minimum_required(VERSION 3.13)
project(pam_ftc_double LANGUAGES C)

add_library(pam_ftc STATIC pam_ftc.c)
target_include_directories(pam_ftc PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
set_target_properties(pam_ftc PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
# Results are compared bit for bit across compilers: never contract a*b + c into an FMA.
target_compile_options(pam_ftc PRIVATE $<$<C_COMPILER_ID:GNU,Clang>:-ffp-contract=off>)
# libm (sqrt, fabs, tanh), native and cross builds alike (newlib's libm.a for arm-none-eabi).
if(NOT MSVC)
  target_link_libraries(pam_ftc PUBLIC m)
endif()
