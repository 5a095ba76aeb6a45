#pragma once
/// F2F_VECTOR_CLONES before a function: compiled for the build's baseline and for AVX2, the
/// version picked when the program loads (GCC's target_clones), for the per-pixel loops that run
/// on every frame (the sensor model, the heightmap's flying-pixel filter). Sanitizer builds keep
/// one version (an ifunc resolver can run before the sanitizer's runtime).
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define F2F_SANITIZED 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(memory_sanitizer) || __has_feature(thread_sanitizer)
#define F2F_SANITIZED 1
#endif
#endif
#if defined(__x86_64__) && defined(__GNUC__) && !defined(F2F_SANITIZED)
#define F2F_VECTOR_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define F2F_VECTOR_CLONES
#endif
