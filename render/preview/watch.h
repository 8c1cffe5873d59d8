// matgraph — render/preview/watch.h
// Re-render when files on disk change: poll the modification times (and sizes) of every file in a folder.
#pragma once

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <string>

namespace matgraph::render {

/// A snapshot of the regular files under a folder (recursively): path -> (mtime, size).
struct FileStamp {
    std::filesystem::file_time_type mtime{};
    std::uintmax_t size = 0;
    bool operator==(const FileStamp&) const = default;
};
using FolderSnapshot = std::map<std::filesystem::path, FileStamp>;

/// Reads the snapshot; a folder that does not exist (mid atomic replace) gives an empty snapshot.
FolderSnapshot snapshot_folder(const std::filesystem::path& dir);

struct WatchOptions {
    int poll_ms = 200;             ///< polling period
    int settle_ms = 100;           ///< after a change, wait until the folder is unchanged this long
    int max_renders = 0;           ///< stop after this many renders, the first included (0 = no limit)
    double timeout_s = 0;          ///< stop after this many seconds (0 = no limit)
    std::function<bool()> stop;    ///< optional: polled; true stops the loop
};

struct WatchResult {
    int renders = 0;          ///< render calls made (successful or not)
    int failures = 0;         ///< render calls that returned false
    bool timed_out = false;   ///< stopped by timeout_s
};

/// Renders once, then again each time a file under `dir` is added, removed or modified, until a limit is
/// reached. `render(index)` (0-based) returns false on failure; the loop keeps watching after a failure (an
/// artist mid-save gets a preview again on the next save).
WatchResult watch_folder(const std::filesystem::path& dir, const WatchOptions& o,
                         const std::function<bool(int index)>& render);

}  // namespace matgraph::render
