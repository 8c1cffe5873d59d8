// matgraph — render/preview/watch.cpp
#include "render/preview/watch.h"

#include <algorithm>
#include <thread>

namespace matgraph::render {

FolderSnapshot snapshot_folder(const std::filesystem::path& dir) {
    FolderSnapshot snap;
    std::error_code ec;
    std::filesystem::recursive_directory_iterator it(dir, ec), end;
    for (; !ec && it != end; it.increment(ec)) {
        std::error_code e2;
        if (!it->is_regular_file(e2) || e2) continue;
        FileStamp st;
        st.mtime = it->last_write_time(e2);
        if (e2) continue;  // vanished between listing and stat: the next poll sees the new state
        st.size = it->file_size(e2);
        if (e2) continue;
        snap[it->path().lexically_relative(dir)] = st;
    }
    return snap;
}

WatchResult watch_folder(const std::filesystem::path& dir, const WatchOptions& o,
                         const std::function<bool(int index)>& render) {
    using clock = std::chrono::steady_clock;
    const auto start = clock::now();
    WatchResult res;
    auto expired = [&] {
        if (o.timeout_s > 0 && std::chrono::duration<double>(clock::now() - start).count() >= o.timeout_s) {
            res.timed_out = true;
            return true;
        }
        return o.stop && o.stop();
    };
    auto do_render = [&] {
        if (!render(res.renders)) ++res.failures;
        ++res.renders;
        return o.max_renders > 0 && res.renders >= o.max_renders;
    };
    FolderSnapshot last = snapshot_folder(dir);
    if (do_render()) return res;
    const auto poll = std::chrono::milliseconds(std::max(1, o.poll_ms));
    const auto settle = std::chrono::milliseconds(std::max(0, o.settle_ms));
    while (!expired()) {
        std::this_thread::sleep_for(poll);
        FolderSnapshot now = snapshot_folder(dir);
        if (now == last) continue;
        // A save writes several files (or swaps the folder): wait until it is quiet, then render once.
        for (;;) {
            std::this_thread::sleep_for(settle);
            FolderSnapshot again = snapshot_folder(dir);
            if (again == now) break;
            now = std::move(again);
            if (expired()) return res;
        }
        last = std::move(now);
        if (do_render()) return res;
    }
    return res;
}

}  // namespace matgraph::render
