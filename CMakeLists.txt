cmake_minimum_required(VERSION 3.25)
project(handtrack VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
	set(CMAKE_BUILD_TYPE Release)
endif()

option(HANDTRACK_WERROR "Treat warnings as errors" OFF)
option(HANDTRACK_TESTS "Build the tests" ON)
option(HANDTRACK_SANITIZE "Build everything with AddressSanitizer and UBSan (scripts/asan)" OFF)
option(HANDTRACK_FUZZ "Build the libFuzzer targets in fuzz/ (clang; implies HANDTRACK_SANITIZE)"
	OFF)

include(GNUInstallDirs)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

find_package(OpenCV 4.6 REQUIRED COMPONENTS core imgproc imgcodecs videoio objdetect video ml features2d flann)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)
# toml++ (libtomlplusplus-dev) for handtrackd's config file, used header-only: Debian's CMake
# package file for it names a shared library that the package does not ship.
find_path(TOMLPLUSPLUS_INCLUDE_DIR toml++/toml.h REQUIRED)
# Cameras: libcamera, and libjpeg-turbo for MJPEG from V4L2 devices.
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBCAMERA REQUIRED IMPORTED_TARGET libcamera)
pkg_check_modules(TURBOJPEG REQUIRED IMPORTED_TARGET libturbojpeg)
# The overlay's PNG files (platform/image_encoder.cpp): libpng directly, not OpenCV's imgcodecs,
# which would map its codec libraries into the daemon.
# (png.h is on the compiler's own search path, in Debian's /usr/include, native or sysroot.)
find_library(HANDTRACK_PNG_LIBRARY NAMES png16 png REQUIRED)

add_compile_options(-Wall -Wextra)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
	# GCC 12 warns of overlapping memcpy in std::string assignments of short literals once
	# they are inlined (GCC bugs 105329 and 105651, fixed in 13): a false positive.
	add_compile_options(-Wno-restrict)
endif()
if(HANDTRACK_WERROR)
	add_compile_options(-Werror)
endif()
if(HANDTRACK_FUZZ)
	if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
		message(FATAL_ERROR "HANDTRACK_FUZZ needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++-14")
	endif()
	set(HANDTRACK_SANITIZE ON)
	# Coverage feedback from the library the targets call, not only from the targets; the
	# tests built beside them carry it too and run as usual (the sanitizer runtimes provide
	# the hooks), so the sanitizer tests and the fuzz targets share one build (scripts/asan,
	# scripts/fuzz).
	add_compile_options(-fsanitize=fuzzer-no-link)
endif()
if(HANDTRACK_SANITIZE)
	# -fno-sanitize-recover: undefined behaviour ends the process, so it fails the test.
	add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined
		-fno-omit-frame-pointer)
	add_link_options(-fsanitize=address,undefined)
endif()

file(GLOB HANDTRACK_SOURCES CONFIGURE_DEPENDS src/*.cpp platform/*.cpp)
# The file: source's plugin entry and handtrackd's loader of it (below) are not library code.
list(REMOVE_ITEM HANDTRACK_SOURCES "${CMAKE_SOURCE_DIR}/src/file_source_plugin.cpp"
	"${CMAKE_SOURCE_DIR}/platform/file_source_loader.cpp"
	"${CMAKE_SOURCE_DIR}/platform/libcamera_source_plugin.cpp"
	"${CMAKE_SOURCE_DIR}/platform/libcamera_source_loader.cpp"
	"${CMAKE_SOURCE_DIR}/platform/plugin_loader.cpp")
add_library(handtrack STATIC ${HANDTRACK_SOURCES})
target_include_directories(handtrack PUBLIC include PRIVATE src platform
	${TOMLPLUSPLUS_INCLUDE_DIR})
target_link_libraries(handtrack PUBLIC ${OpenCV_LIBS} Eigen3::Eigen nlohmann_json::nlohmann_json
	Threads::Threads PRIVATE PkgConfig::LIBCAMERA PkgConfig::TURBOJPEG ${HANDTRACK_PNG_LIBRARY})
target_compile_definitions(handtrack PUBLIC HANDTRACK_VERSION="${PROJECT_VERSION}"
	HANDTRACK_DEFAULT_MODEL="${CMAKE_SOURCE_DIR}/models/hand_detector.yml.gz"
	HANDTRACK_DEFAULT_PROFILES="${CMAKE_SOURCE_DIR}/profiles/profiles.json")

# The Haar cascade repeats OpenCV's float and double expressions one rounding at a time, to
# give its rectangles exactly: no fused multiply-add, whatever the target's default; and no errno
# from sqrt (its argument is positive), which would keep its row loops from vectorising.
set_source_files_properties(src/haar_cascade.cpp PROPERTIES COMPILE_OPTIONS
	"-ffp-contract=off;-fno-math-errno")
# SIFT: no errno from sqrt and no trapping float operations, so that its gradient loops
# vectorise (neither changes a result); one rounding per operation on every target, so that
# its keypoints do not depend on the instruction set.
set_source_files_properties(src/sift.cpp PROPERTIES COMPILE_OPTIONS
	"-ffp-contract=off;-fno-math-errno;-fno-trapping-math")
# AreaResize and the Gaussian mixture repeat OpenCV's float sums (INTER_AREA, MOG2), so they
# must fuse multiply-adds where Debian's OpenCV does: on arm64, whose baseline has them (both
# sides fuse), not on armhf, whose baseline (VFPv3-D16) has none while our flags allow VFPv4's
# (the mixture's masks left OpenCV's from the fifth frame of a clip there). (x86-64's baseline
# has none.)
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^arm" AND NOT CMAKE_SYSTEM_PROCESSOR MATCHES "^(arm64|ARM64)$")
	set_source_files_properties(src/downscale.cpp src/gaussian_mixture.cpp PROPERTIES
		COMPILE_OPTIONS -ffp-contract=off)
endif()

# LBP kernels: one generic source (src/simd/lbp_kernel.hpp) compiled once per
# instruction set; src/lbp.cpp picks one at run time.
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
	target_sources(handtrack PRIVATE src/simd/lbp_sse2.cpp src/simd/lbp_avx2.cpp)
	set_source_files_properties(src/simd/lbp_avx2.cpp PROPERTIES COMPILE_OPTIONS -mavx2)
	target_compile_definitions(handtrack PRIVATE HANDTRACK_LBP_SSE2 HANDTRACK_LBP_AVX2)
	# The colour-binning kernels (src/simd/colour_kernel.hpp), likewise.
	target_sources(handtrack PRIVATE src/simd/colour_sse2.cpp src/simd/colour_avx2.cpp)
	set_source_files_properties(src/simd/colour_avx2.cpp PROPERTIES COMPILE_OPTIONS -mavx2)
	target_compile_definitions(handtrack PRIVATE HANDTRACK_COLOUR_SSE2 HANDTRACK_COLOUR_AVX2)
	# The component labeller's run finders (src/simd/runs_kernel.hpp), likewise.
	target_sources(handtrack PRIVATE src/simd/runs_sse2.cpp src/simd/runs_avx2.cpp)
	set_source_files_properties(src/simd/runs_avx2.cpp PROPERTIES COMPILE_OPTIONS -mavx2)
	target_compile_definitions(handtrack PRIVATE HANDTRACK_RUNS_SSE2 HANDTRACK_RUNS_AVX2)
	# TemplateMatcher's cross term (src/simd/correlation_kernel.hpp), likewise.
	target_sources(handtrack PRIVATE src/simd/correlation_sse2.cpp src/simd/correlation_avx2.cpp)
	set_source_files_properties(src/simd/correlation_avx2.cpp PROPERTIES COMPILE_OPTIONS -mavx2)
	target_compile_definitions(handtrack PRIVATE HANDTRACK_CORRELATION_SSE2
		HANDTRACK_CORRELATION_AVX2)
	# HaarCascade's stump over eight windows (src/simd/haar_avx2.cpp).
	target_sources(handtrack PRIVATE src/simd/haar_avx2.cpp)
	set_source_files_properties(src/simd/haar_avx2.cpp PROPERTIES COMPILE_OPTIONS
		"-mavx2;-ffp-contract=off")
	target_compile_definitions(handtrack PRIVATE HANDTRACK_HAAR_AVX2)
	# The Gaussian mixture's row kernel (src/simd/mixture_kernel.hpp), likewise.
	target_sources(handtrack PRIVATE src/simd/mixture_sse2.cpp src/simd/mixture_avx2.cpp)
	set_source_files_properties(src/simd/mixture_sse2.cpp PROPERTIES COMPILE_OPTIONS
		-ffp-contract=off)
	set_source_files_properties(src/simd/mixture_avx2.cpp PROPERTIES COMPILE_OPTIONS
		"-mavx2;-ffp-contract=off")
	target_compile_definitions(handtrack PRIVATE HANDTRACK_MIXTURE_SSE2 HANDTRACK_MIXTURE_AVX2)
	# The factor-2 block mean (src/simd/halve_kernel.hpp): downscale.cpp has the baseline's.
	target_sources(handtrack PRIVATE src/simd/halve_avx2.cpp)
	set_source_files_properties(src/simd/halve_avx2.cpp PROPERTIES COMPILE_OPTIONS -mavx2)
	target_compile_definitions(handtrack PRIVATE HANDTRACK_HALVE_AVX2)
elseif(CMAKE_SYSTEM_PROCESSOR MATCHES "^(aarch64|arm64|ARM64|arm)")
	target_sources(handtrack PRIVATE src/simd/lbp_neon.cpp src/simd/runs_neon.cpp)
	if(NOT CMAKE_SYSTEM_PROCESSOR MATCHES "^(aarch64|arm64|ARM64)$")
		set_source_files_properties(src/simd/lbp_neon.cpp src/simd/runs_neon.cpp
			PROPERTIES COMPILE_OPTIONS -mfpu=neon)
	endif()
	target_compile_definitions(handtrack PRIVATE HANDTRACK_LBP_NEON HANDTRACK_RUNS_NEON)
	target_sources(handtrack PRIVATE src/simd/colour_neon.cpp)
	if(NOT CMAKE_SYSTEM_PROCESSOR MATCHES "^(aarch64|arm64|ARM64)$")
		set_source_files_properties(src/simd/colour_neon.cpp PROPERTIES COMPILE_OPTIONS -mfpu=neon)
	endif()
	target_compile_definitions(handtrack PRIVATE HANDTRACK_COLOUR_NEON)
	target_sources(handtrack PRIVATE src/simd/correlation_neon.cpp)
	if(NOT CMAKE_SYSTEM_PROCESSOR MATCHES "^(aarch64|arm64|ARM64)$")
		set_source_files_properties(src/simd/correlation_neon.cpp PROPERTIES COMPILE_OPTIONS
			-mfpu=neon)
	endif()
	target_compile_definitions(handtrack PRIVATE HANDTRACK_CORRELATION_NEON)
	# The mixture kernel (src/simd/mixture_kernel.hpp) is built with the scalar code's
	# contraction: on AArch64, whose baseline has FMA, GCC fuses a multiply into the add or
	# subtraction that alone uses it, in gaussian_mixture.cpp as in Debian's OpenCV (whose masks
	# the scalar code gives), and in the kernel's lanes the same ones, their expressions being
	# the scalar ones (GaussianMixture.* compares both under qemu-aarch64). 32-bit ARM's kernel
	# does no pixel.
	target_sources(handtrack PRIVATE src/simd/mixture_neon.cpp)
	if(NOT CMAKE_SYSTEM_PROCESSOR MATCHES "^(aarch64|arm64|ARM64)$")
		set_source_files_properties(src/simd/mixture_neon.cpp PROPERTIES COMPILE_OPTIONS
			-mfpu=neon)
	endif()
	target_compile_definitions(handtrack PRIVATE HANDTRACK_MIXTURE_NEON)
	# HaarCascade's stages over eight windows (src/simd/haar_neon.cpp): AArch64 only, for
	# the gate's double vectors.
	if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(aarch64|arm64|ARM64)$")
		target_sources(handtrack PRIVATE src/simd/haar_neon.cpp)
		set_source_files_properties(src/simd/haar_neon.cpp PROPERTIES COMPILE_OPTIONS
			-ffp-contract=off)
		target_compile_definitions(handtrack PRIVATE HANDTRACK_HAAR_NEON)
	endif()
endif()

add_executable(handtrack-tool tools/handtrack.cpp tools/detect_commands.cpp
	tools/bench_command.cpp)
set_target_properties(handtrack-tool PROPERTIES OUTPUT_NAME handtrack)
target_include_directories(handtrack-tool PRIVATE platform)
target_link_libraries(handtrack-tool PRIVATE handtrack CLI11::CLI11)

# handtrackd reads file: sources through a plugin (include/handtrack/file_source.hpp): OpenCV's
# videoio and imgcodecs, with the codec libraries they pull in, would make up half of its
# resident memory. platform/file_source_loader.cpp defines open_file_source in the executable,
# so src/file_source.cpp is never taken from the library; --as-needed then leaves videoio and
# imgcodecs out of its NEEDED list (DaemonTest.MapsNoVideoCodecLibraries checks the maps).
# The plugin sits at the same path relative to the binary in the build and installed trees.
file(RELATIVE_PATH HANDTRACK_PLUGIN_DIR "/prefix/${CMAKE_INSTALL_BINDIR}"
	"/prefix/${CMAKE_INSTALL_LIBDIR}/handtrack")
add_executable(handtrackd tools/handtrackd.cpp platform/file_source_loader.cpp
	platform/libcamera_source_loader.cpp platform/plugin_loader.cpp)
target_include_directories(handtrackd PRIVATE platform)
target_link_libraries(handtrackd PRIVATE handtrack CLI11::CLI11 ${CMAKE_DL_LIBS})
target_link_options(handtrackd PRIVATE LINKER:--as-needed)
target_compile_definitions(handtrackd PRIVATE HANDTRACK_PLUGIN_DIR="${HANDTRACK_PLUGIN_DIR}")
add_library(handtrack_file_source MODULE src/file_source.cpp src/file_source_plugin.cpp)
target_include_directories(handtrack_file_source PRIVATE include)
target_link_libraries(handtrack_file_source PRIVATE opencv_videoio opencv_core)
cmake_path(ABSOLUTE_PATH HANDTRACK_PLUGIN_DIR BASE_DIRECTORY "${CMAKE_BINARY_DIR}/bin"
	NORMALIZE OUTPUT_VARIABLE HANDTRACK_PLUGIN_BUILD_DIR)
set_target_properties(handtrack_file_source PROPERTIES PREFIX "" OUTPUT_NAME file_source
	CXX_VISIBILITY_PRESET hidden LIBRARY_OUTPUT_DIRECTORY "${HANDTRACK_PLUGIN_BUILD_DIR}")
add_dependencies(handtrackd handtrack_file_source)
# The libcamera: source likewise (platform/libcamera_source.hpp): libcamera brings GnuTLS,
# LTTng (with two threads of its own), libdw and more, 5 MB of the daemon's resident set. The
# plugin holds its own copy of the V4L2 negotiation and pixel conversion it shares with v4l2:.
add_library(handtrack_libcamera_source MODULE platform/libcamera_source.cpp
	platform/libcamera_source_plugin.cpp platform/v4l2_source.cpp platform/v4l2_camera.cpp
	platform/v4l2_io.cpp platform/pixel_convert.cpp)
target_include_directories(handtrack_libcamera_source PRIVATE include platform)
target_link_libraries(handtrack_libcamera_source PRIVATE PkgConfig::LIBCAMERA
	PkgConfig::TURBOJPEG opencv_imgproc opencv_core)
set_target_properties(handtrack_libcamera_source PROPERTIES PREFIX "" OUTPUT_NAME libcamera_source
	CXX_VISIBILITY_PRESET hidden LIBRARY_OUTPUT_DIRECTORY "${HANDTRACK_PLUGIN_BUILD_DIR}")
add_dependencies(handtrackd handtrack_libcamera_source)

# The V4L2 test producer (scripts/vm-test): writes a clip's frames into a v4l2loopback device,
# in lockstep with handtrackd's reports. A test tool, not part of the daemon.
add_executable(handtrack_v4l2_feed tools/v4l2_feed.cpp)
target_include_directories(handtrack_v4l2_feed PRIVATE platform)
target_link_libraries(handtrack_v4l2_feed PRIVATE handtrack CLI11::CLI11 opencv_videoio
	opencv_imgproc)

if(HANDTRACK_TESTS)
	enable_testing()
	find_package(GTest REQUIRED)
	file(GLOB HANDTRACK_TEST_SOURCES CONFIGURE_DEPENDS tests/*_test.cpp)
	add_executable(handtrack_tests ${HANDTRACK_TEST_SOURCES})
	target_include_directories(handtrack_tests PRIVATE src tests)
	target_link_libraries(handtrack_tests PRIVATE handtrack GTest::gtest GTest::gtest_main)
	set(HANDTRACK_TEST_TOOL "$<TARGET_FILE:handtrack-tool>")
	set(HANDTRACK_TEST_DAEMON "$<TARGET_FILE:handtrackd>")
	set(HANDTRACK_EMULATED OFF)
	if(CMAKE_CROSSCOMPILING AND CMAKE_CROSSCOMPILING_EMULATOR)
		set(HANDTRACK_EMULATED ON)
	endif()
	if(HANDTRACK_EMULATED)
		# Cross-built and run under qemu-user (toolchains/): the tests start the tools as
		# child processes, which the host cannot run without binfmt_misc, so they start
		# host scripts that run them under the same emulator.
		list(JOIN CMAKE_CROSSCOMPILING_EMULATOR "\" \"" emulator)
		foreach(tool handtrack-tool handtrackd)
			file(GENERATE OUTPUT "${CMAKE_BINARY_DIR}/emulated/$<TARGET_FILE_NAME:${tool}>"
				CONTENT "#!/bin/sh\nexec \"${emulator}\" \"$<TARGET_FILE:${tool}>\" \"$@\"\n"
				FILE_PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE GROUP_READ
				GROUP_EXECUTE WORLD_READ WORLD_EXECUTE)
		endforeach()
		set(HANDTRACK_TEST_TOOL "${CMAKE_BINARY_DIR}/emulated/$<TARGET_FILE_NAME:handtrack-tool>")
		set(HANDTRACK_TEST_DAEMON "${CMAKE_BINARY_DIR}/emulated/$<TARGET_FILE_NAME:handtrackd>")
	endif()
	target_compile_definitions(handtrack_tests PRIVATE
		HANDTRACK_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
		HANDTRACK_TOOL="${HANDTRACK_TEST_TOOL}"
		HANDTRACKD="${HANDTRACK_TEST_DAEMON}")
	add_dependencies(handtrack_tests handtrack-tool handtrackd)
	include(GoogleTest)
	option(HANDTRACK_TEST_SHARDS
		"Emulated: one ctest test per shard of a suite (toolchains/gtest-shards.cmake)" ON)
	if(HANDTRACK_EMULATED AND HANDTRACK_TEST_SHARDS)
		# HANDTRACK_EMULATED=1 lets tests on large data take less of it (never weaker
		# assertions); one process per test would spend most of the run loading libraries.
		file(GENERATE OUTPUT "${CMAKE_BINARY_DIR}/handtrack_tests_shards.cmake" CONTENT
"set(HANDTRACK_TEST_EXECUTABLE [==[$<TARGET_FILE:handtrack_tests>]==])
set(HANDTRACK_TEST_EMULATOR [==[${CMAKE_CROSSCOMPILING_EMULATOR}]==])
set(HANDTRACK_TEST_WORKING_DIRECTORY [==[${CMAKE_BINARY_DIR}]==])
set(HANDTRACK_TEST_ENVIRONMENT HANDTRACK_EMULATED=1)
set(HANDTRACK_TESTS_PER_SHARD 8)
include([==[${CMAKE_SOURCE_DIR}/toolchains/gtest-shards.cmake]==])
")
		set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES
			"${CMAKE_BINARY_DIR}/handtrack_tests_shards.cmake")
	elseif(HANDTRACK_EMULATED)
		gtest_discover_tests(handtrack_tests DISCOVERY_TIMEOUT 60
			PROPERTIES ENVIRONMENT HANDTRACK_EMULATED=1)
	else()
		gtest_discover_tests(handtrack_tests DISCOVERY_TIMEOUT 60)
	endif()
	# gpsd-style regression (scripts/regress, docs/RECORDING.md): one test per golden file
	# tests/golden/SCENE-MODE.jsonl, the scene recorded and replayed through the real daemon.
	file(GLOB HANDTRACK_GOLDEN CONFIGURE_DEPENDS tests/golden/*.jsonl)
	foreach(golden ${HANDTRACK_GOLDEN})
		get_filename_component(name ${golden} NAME_WE)
		string(REGEX REPLACE "^(.*)-([^-]*)$" "\\1" scene ${name})
		string(REGEX REPLACE "^(.*)-([^-]*)$" "\\2" mode ${name})
		add_test(NAME Regress.${scene}.${mode}
			COMMAND ${CMAKE_SOURCE_DIR}/scripts/regress --build ${CMAKE_BINARY_DIR}
				${scene}:${mode})
		set_tests_properties(Regress.${scene}.${mode} PROPERTIES ENVIRONMENT
			"HANDTRACKD=${HANDTRACK_TEST_DAEMON};HANDTRACK_TOOL=${HANDTRACK_TEST_TOOL}")
	endforeach()
endif()

# Fuzz targets and the replay of their regressions (fuzz/CMakeLists.txt).
if(HANDTRACK_TESTS OR HANDTRACK_FUZZ)
	add_subdirectory(fuzz)
endif()

# Heap allocations per frame (bench/heap_counter replaces malloc and friends, so each user is
# its own program), and the daemon under load (64 readers + 8 stalled clients against itself
# alone) and over a long soak (RSS, and heap calls through the same counter preloaded into
# handtrackd). Not with the sanitizers, whose runtimes own malloc.
if(NOT HANDTRACK_SANITIZE)
	add_executable(handtrack_allocations bench/allocations.cpp bench/heap_counter.cpp)
	target_link_libraries(handtrack_allocations PRIVATE handtrack)
	if(HANDTRACK_TESTS)
		# One OpenCV thread, so that each allocation lands in the stage that made it
		# (TBB's workers would count into whichever stage was running). 1,000 frames after
		# warm-up, the count issue 6 asks for, in every mode.
		add_test(NAME Allocations.FastStagesMakeNone
			COMMAND handtrack_allocations --frames 1000 --warmup 100 --threads 1
				--modes T,DT,DTL --kernels fast
				--require-zero resize,colour,face,skin,background,clusters,hands)
		# The same on real footage (a signer, face and both hands: the synthetic scene
		# never meets some of the paths, nor their high-water marks), skipped without
		# the shared data.
		add_test(NAME Allocations.RealClipMakesNone
			COMMAND sh -c "clip=\"\${HANDTRACK_DATA:-${CMAKE_SOURCE_DIR}/../shared/data}/eval/clips/slp_test_video.mp4\"; \
				if [ ! -f \"\$clip\" ]; then echo \"skipped: no \$clip\"; exit 77; fi; \
				exec \"$<TARGET_FILE:handtrack_allocations>\" --frames 300 --warmup 100 \
				--threads 1 --size 320x240 --clip \"\$clip\" --modes T,DT,DTL --kernels fast \
				--require-zero resize,colour,face,skin,background,clusters,hands")
		set_tests_properties(Allocations.RealClipMakesNone PROPERTIES SKIP_RETURN_CODE 77)
	endif()
	if(HANDTRACK_TESTS)
		# Sift allocates nothing after construction (tests/sift_allocations.cpp): counted
		# by the same replacement malloc, so in a program of its own.
		add_executable(handtrack_sift_alloc_test tests/sift_allocations.cpp
			bench/heap_counter.cpp)
		target_include_directories(handtrack_sift_alloc_test PRIVATE bench)
		target_link_libraries(handtrack_sift_alloc_test PRIVATE handtrack GTest::gtest
			GTest::gtest_main)
		gtest_discover_tests(handtrack_sift_alloc_test DISCOVERY_TIMEOUT 60)
	endif()
	add_library(handtrack_heap_counter SHARED bench/heap_counter.cpp)
	foreach(tool load soak)
		add_executable(handtrack_${tool} bench/daemon_${tool}.cpp)
		target_link_libraries(handtrack_${tool} PRIVATE handtrack)
		target_compile_definitions(handtrack_${tool} PRIVATE
			HANDTRACKD="$<TARGET_FILE:handtrackd>"
			HEAP_COUNTER_LIBRARY="$<TARGET_FILE:handtrack_heap_counter>")
		add_dependencies(handtrack_${tool} handtrackd handtrack_heap_counter)
	endforeach()
endif()

find_package(benchmark QUIET)
if(benchmark_FOUND)
	add_executable(handtrack_bench bench/lbp_bench.cpp bench/learning_bench.cpp bench/ccl_bench.cpp)
	target_link_libraries(handtrack_bench PRIVATE handtrack benchmark::benchmark)
	# bench/ccl_bench.cpp takes its real masks from tests/test_data.hpp.
	target_include_directories(handtrack_bench PRIVATE tests)
	target_compile_definitions(handtrack_bench PRIVATE HANDTRACK_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
	target_sources(handtrack_bench PRIVATE bench/colour_bench.cpp bench/morphology_bench.cpp
		bench/template_match_bench.cpp bench/cascade_bench.cpp bench/sift_bench.cpp
		bench/mixture_bench.cpp)
endif()

# Installation: the daemon and the tool, and what they load at run time beside them
# (src/data_files.cpp finds PREFIX/share/handtrack from PREFIX/bin).
install(TARGETS handtrackd handtrack-tool RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(TARGETS handtrack_file_source handtrack_libcamera_source
	LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/handtrack)
install(FILES models/hand_detector.yml.gz DESTINATION ${CMAKE_INSTALL_DATADIR}/handtrack/models)
install(FILES profiles/profiles.json DESTINATION ${CMAKE_INSTALL_DATADIR}/handtrack/profiles)
install(FILES docs/PROTOCOL.md docs/protocol.schema.json examples/client.py
	DESTINATION ${CMAKE_INSTALL_DOCDIR})
# systemd: the service (Type=notify, watchdog, hardened), its socket, and its user.
install(FILES systemd/handtrackd.service systemd/handtrackd.socket
	DESTINATION lib/systemd/system)
install(FILES systemd/handtrack.sysusers DESTINATION lib/sysusers.d
	RENAME handtrack.conf)
# The documented default configuration (the unit starts handtrackd --config with it). Its place
# is worked out when installing, as GNUInstallDirs does for the prefix /usr: PREFIX/etc, but /etc
# beside a prefix that ends in /usr, which is also how it reaches /etc in the package (cpack
# installs under STAGING/usr).
install(CODE "set(HANDTRACK_SOURCE_CONFIG \"${CMAKE_SOURCE_DIR}/config/handtrackd.toml\")")
install(CODE [[
	string(REGEX REPLACE "/usr$" "" handtrack_root "${CMAKE_INSTALL_PREFIX}")
	if(handtrack_root STREQUAL CMAKE_INSTALL_PREFIX)
		set(handtrack_root "${CMAKE_INSTALL_PREFIX}")
	endif()
	file(INSTALL DESTINATION "${handtrack_root}/etc/handtrack" TYPE FILE FILES
		"${HANDTRACK_SOURCE_CONFIG}")
]])

# A Debian package (cpack -G DEB in the build folder); its run-time dependencies come from
# dpkg-shlibdeps on the installed binaries, so they follow what the build linked.
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME handtrack)
set(CPACK_PACKAGE_CONTACT "handtrack developers <handtrack@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY
	"real-time two-hand tracker daemon publishing both hands over a UNIX socket")
set(CPACK_DEBIAN_PACKAGE_SECTION video)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
# Not a library dependency: the face detector's Haar cascade (Config face.cascade).
set(CPACK_DEBIAN_PACKAGE_DEPENDS "opencv-data")
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
# conffiles: dpkg keeps an edited /etc/handtrack/handtrackd.toml across upgrades.
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA ${CMAKE_SOURCE_DIR}/systemd/postinst
	${CMAKE_SOURCE_DIR}/config/conffiles)
include(CPack)
if(HANDTRACK_TESTS AND NOT CMAKE_CROSSCOMPILING)
	add_test(NAME Package.DebianPackageHoldsTheDaemonItsDataAndDependencies
		COMMAND ${CMAKE_SOURCE_DIR}/tests/package_test.sh ${CMAKE_BINARY_DIR})
endif()
