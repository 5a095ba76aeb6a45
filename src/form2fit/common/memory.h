#pragma once
/// The process's memory allocator, set up for libtorch's many short-lived tensors.

namespace form2fit {

/// Makes glibc's malloc keep large freed blocks for reuse instead of handing each one back to the
/// kernel. By default every block above 128 KiB gets its own mmap and is unmapped on free (the
/// threshold rises only after such a block is freed), so every layer's output tensor of a network
/// forward costs fresh page faults: one fruits plan took 378 ms that way against 157 ms with this
/// (docs/BENCHMARKS.md). Blocks up to 32 MiB (glibc's largest threshold) come from the heap, and
/// the heap is trimmed only when 256 MiB are free at its top. Call once, early, before threads
/// start. Returns false when the allocator refused a setting (not glibc, or other limits).
bool KeepFreedMemoryForReuse();

}  // namespace form2fit
