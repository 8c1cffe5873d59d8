// matgraph — graph/memory.cpp
#include "graph/memory.h"

#include <cstdlib>
#include <cstring>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace matgraph {

bool keep_freed_memory_for_reuse() {
    const char* env = std::getenv("MATGRAPH_KEEP_FREED_MEMORY");
    if (env && std::strcmp(env, "0") == 0) return false;
#if defined(__GLIBC__)
    // 32 MiB is glibc's largest mmap threshold: buffers below it come from the heap and are reused; the trim
    // threshold keeps the heap's free top from being handed back after every evaluation.
    const bool mmap_ok = mallopt(M_MMAP_THRESHOLD, 32 << 20) == 1;
    const bool trim_ok = mallopt(M_TRIM_THRESHOLD, 1 << 30) == 1;
    return mmap_ok && trim_ok;
#else
    return false;
#endif
}

}  // namespace matgraph
