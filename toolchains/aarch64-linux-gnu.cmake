# Cross-compiling handtrack for 64-bit ARM (aarch64, Debian arm64), for example:
#   scripts/sysroot arm64 build/sysroot-arm64
#   cmake -S . -B build-arm64 -DCMAKE_TOOLCHAIN_FILE=toolchains/aarch64-linux-gnu.cmake \
#         [-DHANDTRACK_SYSROOT=DIR] [-DHANDTRACK_CPU_FLAGS="-mcpu=cortex-a72"]
# Target binaries run under qemu-user with the sysroot's libraries (CMAKE_CROSSCOMPILING_EMULATOR),
# so ctest and gtest_discover_tests work unchanged. scripts/cross-test does all of it.
set(HANDTRACK_TRIPLET aarch64-linux-gnu)
set(CMAKE_SYSTEM_PROCESSOR aarch64)
set(HANDTRACK_DEFAULT_SYSROOT sysroot-arm64)
set(HANDTRACK_DEFAULT_CPU_FLAGS "-mcpu=cortex-a53")
set(HANDTRACK_QEMU qemu-aarch64-static)
include(${CMAKE_CURRENT_LIST_DIR}/linux-gnu-common.cmake)
