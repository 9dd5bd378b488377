// HANDTRACK_AVX2_CLONES: a function built twice on x86-64 with GCC, plainly and for AVX2, the
// AVX2 build taken at load time where the CPU has it (GCC's target_clones, an IFUNC). For
// loops the compiler vectorises by itself; a clone must give the plain build's results
// (integer loops, or float ones in files built with -ffp-contract=off).
// Not under the sanitizers: the clones' IFUNC resolvers run before their runtimes start
// (ThreadSanitizer's build crashed at load).
#pragma once

#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) &&                             \
	!defined(__SANITIZE_THREAD__) && !defined(__SANITIZE_ADDRESS__)
#define HANDTRACK_AVX2_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define HANDTRACK_AVX2_CLONES
#endif
