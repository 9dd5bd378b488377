# Test discovery for emulated cross builds (CMakeLists.txt includes it through
# TEST_INCLUDE_FILES, so it runs when ctest starts, as gtest_discover_tests' PRE_TEST mode
# does). Under qemu-user every test process spends about 2 s loading the 249 shared
# libraries that OpenCV pulls in, so one process per test (gtest_discover_tests) would spend
# most of the run loading. Instead each GoogleTest suite becomes one ctest test, split into
# shards of about HANDTRACK_TESTS_PER_SHARD tests (GTEST_TOTAL_SHARDS/GTEST_SHARD_INDEX) so
# that a long suite still runs on both cores. Every test of the binary runs once.
#
# Set by the generated file that includes this one: HANDTRACK_TEST_EXECUTABLE,
# HANDTRACK_TEST_EMULATOR (a list), HANDTRACK_TEST_WORKING_DIRECTORY,
# HANDTRACK_TEST_ENVIRONMENT (a list of NAME=VALUE), HANDTRACK_TESTS_PER_SHARD.
if(NOT EXISTS "${HANDTRACK_TEST_EXECUTABLE}")
	add_test(handtrack_tests_NOT_BUILT "${HANDTRACK_TEST_EXECUTABLE}")
	return()
endif()
execute_process(COMMAND ${HANDTRACK_TEST_EMULATOR} "${HANDTRACK_TEST_EXECUTABLE}" --gtest_list_tests
	OUTPUT_VARIABLE listing RESULT_VARIABLE result TIMEOUT 300)
if(NOT result EQUAL 0)
	message(FATAL_ERROR "listing the tests of ${HANDTRACK_TEST_EXECUTABLE} failed (${result}):\n${listing}")
endif()
string(REPLACE ";" "\\;" listing "${listing}")
string(REPLACE "\n" ";" listing "${listing}")
set(suites "")
foreach(line IN LISTS listing)
	if(line MATCHES "^([^ #][^ ]*)\\.( .*)?$")
		set(suite "${CMAKE_MATCH_1}")
		list(APPEND suites "${suite}")
		set(count_${suite} 0)
	elseif(line MATCHES "^  [^ ]" AND DEFINED suite)
		math(EXPR count_${suite} "${count_${suite}} + 1")
	endif()
endforeach()
foreach(suite IN LISTS suites)
	math(EXPR shards "(${count_${suite}} + ${HANDTRACK_TESTS_PER_SHARD} - 1) / ${HANDTRACK_TESTS_PER_SHARD}")
	if(shards LESS 1)
		set(shards 1)
	endif()
	math(EXPR last "${shards} - 1")
	foreach(shard RANGE ${last})
		set(name "${suite}")
		set(environment ${HANDTRACK_TEST_ENVIRONMENT})
		if(shards GREATER 1)
			set(name "${suite}#${shard}")
			list(APPEND environment GTEST_TOTAL_SHARDS=${shards} GTEST_SHARD_INDEX=${shard})
		endif()
		add_test("${name}" ${HANDTRACK_TEST_EMULATOR} "${HANDTRACK_TEST_EXECUTABLE}"
			"--gtest_filter=${suite}.*")
		set_tests_properties("${name}" PROPERTIES
			WORKING_DIRECTORY "${HANDTRACK_TEST_WORKING_DIRECTORY}"
			ENVIRONMENT "${environment}")
	endforeach()
endforeach()
