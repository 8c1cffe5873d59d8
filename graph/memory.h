// matgraph — graph/memory.h: the process's allocator, tuned for flows of large image buffers.
#pragma once

namespace matgraph {

/// Lets the C allocator keep freed memory for reuse instead of returning it to the kernel at once (glibc:
/// mmap threshold 32 MiB, trim threshold 1 GiB). An image flow frees and re-allocates buffers of the same
/// sizes on every evaluation; without this each large buffer comes back as fresh pages, and faulting them in
/// cost about half of a cold 1024x1024 flow on our machine (bench_flow: 215-219 ms, 118-125 ms with it).
/// Process-wide: the command line and the Python module call it once at start; a C++ host may call it.
/// Does nothing, and returns false, without glibc or when the environment sets MATGRAPH_KEEP_FREED_MEMORY=0.
/// The cost: up to the trim threshold of freed memory stays with the process.
bool keep_freed_memory_for_reuse();

}  // namespace matgraph
