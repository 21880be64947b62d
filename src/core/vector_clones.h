#pragma once

// The kernels marked with this are compiled twice on x86-64 with GCC, for AVX2 and for the
// baseline, and the loader picks one for the processor (their loops are plain array loops that
// the compiler vectorises: with AVX2, 16 lanes of 16 bits or 8 floats).
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__)
#define PALLET_VECTOR_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define PALLET_VECTOR_CLONES
#endif
