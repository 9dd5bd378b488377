# What the two ARM toolchain files share; they set HANDTRACK_TRIPLET, CMAKE_SYSTEM_PROCESSOR,
# HANDTRACK_DEFAULT_SYSROOT (a folder name under build/), HANDTRACK_DEFAULT_CPU_FLAGS and
# HANDTRACK_QEMU, then include this file. CMake reads a toolchain file again for every
# try_compile project: HANDTRACK_SYSROOT and HANDTRACK_CPU_FLAGS reach those through
# CMAKE_TRY_COMPILE_PLATFORM_VARIABLES.
set(CMAKE_SYSTEM_NAME Linux)

# The sysroot (scripts/sysroot): -DHANDTRACK_SYSROOT, else $HANDTRACK_SYSROOT, else
# build/sysroot-ARCH in this source tree.
if(DEFINED ENV{HANDTRACK_SYSROOT} AND NOT "$ENV{HANDTRACK_SYSROOT}" STREQUAL "")
	set(_handtrack_sysroot "$ENV{HANDTRACK_SYSROOT}")
else()
	get_filename_component(_handtrack_sysroot
		"${CMAKE_CURRENT_LIST_DIR}/../build/${HANDTRACK_DEFAULT_SYSROOT}" ABSOLUTE)
endif()
set(HANDTRACK_SYSROOT "${_handtrack_sysroot}" CACHE PATH
	"Target sysroot (scripts/sysroot builds one)")
set(HANDTRACK_CPU_FLAGS "${HANDTRACK_DEFAULT_CPU_FLAGS}" CACHE STRING
	"Target CPU flags, for C and C++ (e.g. -mcpu=cortex-a53)")
set(CMAKE_TRY_COMPILE_PLATFORM_VARIABLES HANDTRACK_SYSROOT HANDTRACK_CPU_FLAGS)
if(NOT EXISTS "${HANDTRACK_SYSROOT}/usr/lib/${HANDTRACK_TRIPLET}")
	message(FATAL_ERROR "No ${HANDTRACK_TRIPLET} sysroot at ${HANDTRACK_SYSROOT}: build one with "
		"scripts/sysroot, or pass -DHANDTRACK_SYSROOT=DIR")
endif()

set(CMAKE_C_COMPILER ${HANDTRACK_TRIPLET}-gcc)
set(CMAKE_CXX_COMPILER ${HANDTRACK_TRIPLET}-g++)
set(CMAKE_LIBRARY_ARCHITECTURE ${HANDTRACK_TRIPLET})
set(CMAKE_SYSROOT "${HANDTRACK_SYSROOT}")
set(CMAKE_FIND_ROOT_PATH "${HANDTRACK_SYSROOT}")
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)

# The CPU flags go into the initial CMAKE_<LANG>_FLAGS (a new build folder picks up a
# changed HANDTRACK_CPU_FLAGS; an existing one keeps its CMAKE_CXX_FLAGS).
set(CMAKE_C_FLAGS_INIT "${HANDTRACK_CPU_FLAGS}")
set(CMAKE_CXX_FLAGS_INIT "${HANDTRACK_CPU_FLAGS}")

# pkg-config (OpenCV's and others' .pc files) looks in the sysroot only.
set(ENV{PKG_CONFIG_SYSROOT_DIR} "${HANDTRACK_SYSROOT}")
set(ENV{PKG_CONFIG_LIBDIR}
	"${HANDTRACK_SYSROOT}/usr/lib/${HANDTRACK_TRIPLET}/pkgconfig:${HANDTRACK_SYSROOT}/usr/share/pkgconfig")

# Target programs (tests, test discovery, custom commands) run under qemu-user, with the
# sysroot's dynamic loader and libraries.
find_program(HANDTRACK_QEMU_PROGRAM ${HANDTRACK_QEMU} REQUIRED)
set(CMAKE_CROSSCOMPILING_EMULATOR "${HANDTRACK_QEMU_PROGRAM};-L;${HANDTRACK_SYSROOT}")
