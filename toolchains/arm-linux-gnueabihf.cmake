# Cross-compiling handtrack for 32-bit ARM with hardware floating point (Debian armhf), for
# example:
#   scripts/sysroot armhf build/sysroot-armhf
#   cmake -S . -B build-armhf -DCMAKE_TOOLCHAIN_FILE=toolchains/arm-linux-gnueabihf.cmake \
#         [-DHANDTRACK_SYSROOT=DIR] [-DHANDTRACK_CPU_FLAGS="-mcpu=cortex-a9 -mfpu=neon"]
# The default CPU is a Cortex-A7 with NEON (Debian's armhf baseline has no NEON; the CPU flags
# make it baseline for the whole build). Target binaries run under qemu-user with the
# sysroot's libraries (CMAKE_CROSSCOMPILING_EMULATOR), so ctest works unchanged.
set(HANDTRACK_TRIPLET arm-linux-gnueabihf)
set(CMAKE_SYSTEM_PROCESSOR armv7l)
set(HANDTRACK_DEFAULT_SYSROOT sysroot-armhf)
set(HANDTRACK_DEFAULT_CPU_FLAGS "-mcpu=cortex-a7 -mfpu=neon-vfpv4 -mfloat-abi=hard")
set(HANDTRACK_QEMU qemu-arm-static)
include(${CMAKE_CURRENT_LIST_DIR}/linux-gnu-common.cmake)
