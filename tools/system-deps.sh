#!/usr/bin/env bash
# The Debian packages that `make test` needs, installed when missing (used by `make test` and .ci/run).
#   tools/system-deps.sh           install what is missing (apt-get, as root); exit 1 with one
#                                  message listing the packages when that is not possible
#   tools/system-deps.sh --list    print the missing packages, install nothing
set -uo pipefail

need=()
have() { command -v "$1" >/dev/null 2>&1; }
have make || need+=(make)
have gcc || need+=(gcc)
have g++ || need+=(g++)
have cmake || need+=(cmake)
have nm || need+=(binutils)
# the sanitizer runtimes that gcc's -fsanitize=address,undefined links against
if have gcc; then
  [ -e "$(gcc -print-file-name=libasan.so 2>/dev/null)" ] || need+=(libasan8)
  [ -e "$(gcc -print-file-name=libubsan.so 2>/dev/null)" ] || need+=(libubsan1)
fi
python3 -c 'import venv, ensurepip' >/dev/null 2>&1 || need+=(python3-venv)
have valgrind || need+=(valgrind)
# embedded target: cross compiler, newlib, QEMU
have arm-none-eabi-gcc || need+=(gcc-arm-none-eabi)
[ -e /usr/lib/arm-none-eabi/newlib/libc.a ] || [ -e /usr/lib/arm-none-eabi/lib/libc.a ] || need+=(libnewlib-arm-none-eabi)
have qemu-system-arm || need+=(qemu-system-arm)
# hardening: libFuzzer (clang and its runtime), cppcheck with the MISRA addon
have clang || need+=(clang)
compgen -G '/usr/lib/llvm-*/lib/clang/*/lib/linux/libclang_rt.fuzzer-x86_64.a' >/dev/null || need+=(libclang-rt-14-dev)
have cppcheck || need+=(cppcheck)
# proofs over the generated C: Frama-C 25 (Eva, WP), WP's Why3 and its SMT solver CVC4
have frama-c || need+=(frama-c-base)
have why3 || need+=(why3)
have cvc4 || need+=(cvc4)

if [ "${1:-}" = "--list" ]; then
  printf '%s\n' "${need[@]}"
  exit 0
fi
[ "${#need[@]}" -eq 0 ] && exit 0

cannot() {
  echo "error: make test needs these Debian packages, and $1:" >&2
  echo "    apt-get install ${need[*]}" >&2
  exit 1
}
[ "$(id -u)" -eq 0 ] || cannot "this is not root (run the line below as root, then make test again)"
have apt-get || cannot "apt-get is not available here (install the equivalents, then make test again)"
echo "installing the system tools make test needs: ${need[*]}"
export DEBIAN_FRONTEND=noninteractive
if ! { apt-get update -qq && apt-get install -y -qq --no-install-recommends "${need[@]}" >/dev/null; }; then
  cannot "apt-get could not install them"
fi
left=$("$0" --list)
[ -z "$left" ] || { need=($left); cannot "they are still missing after apt-get"; }
echo "system tools installed"
