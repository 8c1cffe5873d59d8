// matgraph — core/parallel.cpp
#include "core/parallel.h"

#include <algorithm>
#include <map>
#include <memory>
#include <mutex>

namespace matgraph {

tbb::task_arena& shared_task_arena(int threads) {
    threads = std::max(threads, 1);
    static std::mutex mutex;
    // Never destroyed: arenas outlive every caller, also those running during static destruction.
    static auto* arenas = new std::map<int, std::unique_ptr<tbb::task_arena>>();
    std::lock_guard lock(mutex);
    auto& slot = (*arenas)[threads];
    if (!slot) {
        slot = std::make_unique<tbb::task_arena>(threads);
        slot->initialize();
    }
    return *slot;
}

}  // namespace matgraph
