# CMake toolchain file: the firmware for a Raspberry Pi 4/5 (arm64, Debian 12 / Raspberry Pi OS
# bookworm), built with Debian's cross compiler g++-aarch64-linux-gnu against the arm64 sysroot
# that scripts/arm64-setup.sh unpacks. Tests run under qemu-aarch64-static. See README.md.
#
#   cmake -S firmware -B build-arm64/firmware -G Ninja \
#     -DCMAKE_TOOLCHAIN_FILE=firmware/cross/aarch64-linux-gnu.cmake \
#     -DPOOLCAP_ARM64_SYSROOT=$PWD/build-arm64/sysroot
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)
set(CMAKE_LIBRARY_ARCHITECTURE aarch64-linux-gnu)

set(CMAKE_C_COMPILER aarch64-linux-gnu-gcc)
set(CMAKE_CXX_COMPILER aarch64-linux-gnu-g++)

# try_compile projects read this file again: hand the sysroot on to them.
list(APPEND CMAKE_TRY_COMPILE_PLATFORM_VARIABLES POOLCAP_ARM64_SYSROOT)
if(NOT POOLCAP_ARM64_SYSROOT AND DEFINED ENV{POOLCAP_ARM64_SYSROOT})
  set(POOLCAP_ARM64_SYSROOT $ENV{POOLCAP_ARM64_SYSROOT})
endif()
if(NOT POOLCAP_ARM64_SYSROOT OR NOT EXISTS "${POOLCAP_ARM64_SYSROOT}/usr/include/aarch64-linux-gnu")
  message(FATAL_ERROR "POOLCAP_ARM64_SYSROOT='${POOLCAP_ARM64_SYSROOT}' is not an arm64 sysroot: "
    "run scripts/arm64-setup.sh and pass -DPOOLCAP_ARM64_SYSROOT=<its build-arm64/sysroot>")
endif()
set(CMAKE_SYSROOT "${POOLCAP_ARM64_SYSROOT}")

# Headers, libraries and CMake packages only from the sysroot; programs (pkg-config) from the host.
set(CMAKE_FIND_ROOT_PATH "${CMAKE_SYSROOT}")
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)

# pkg-config must read the arm64 .pc files and prefix their paths with the sysroot.
set(ENV{PKG_CONFIG_DIR} "")
set(ENV{PKG_CONFIG_PATH} "")
set(ENV{PKG_CONFIG_LIBDIR}
  "${CMAKE_SYSROOT}/usr/lib/aarch64-linux-gnu/pkgconfig:${CMAKE_SYSROOT}/usr/lib/pkgconfig:${CMAKE_SYSROOT}/usr/share/pkgconfig")
set(ENV{PKG_CONFIG_SYSROOT_DIR} "${CMAKE_SYSROOT}")

# Test programs (gtest discovery, ctest) run in user-mode emulation with the sysroot's loader and
# libraries. -L makes qemu look up absolute paths in the sysroot first.
find_program(POOLCAP_QEMU_AARCH64 qemu-aarch64-static NO_CMAKE_FIND_ROOT_PATH)
if(NOT POOLCAP_QEMU_AARCH64)
  message(FATAL_ERROR "qemu-aarch64-static not found: run scripts/arm64-setup.sh")
endif()
set(CMAKE_CROSSCOMPILING_EMULATOR "${POOLCAP_QEMU_AARCH64};-L;${CMAKE_SYSROOT}")
