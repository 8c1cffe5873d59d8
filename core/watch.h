// matgraph — core/watch.h
// Noticing that files on disk changed: inotify on a folder and its subfolders (Linux), no polling. Used by
// `matgraph preview --watch` and by the studio server.
#pragma once

#include <filesystem>
#include <functional>
#include <map>
#include <string>
#include <vector>

namespace matgraph {

/// One change under a watched folder. `path` is relative to the folder ("" = the folder itself was replaced,
/// e.g. by an atomic save that swaps the whole folder). `complete` is true when the change is finished (a file
/// closed after writing, renamed into place, deleted); false while it may still be in progress (modified,
/// created), as a paint program mid-save leaves it.
struct FolderEvent {
    std::filesystem::path path;
    bool complete = false;
};

/// Watches one folder recursively with inotify. Subfolders created later are watched too, and a folder
/// replaced under its name (renamed into place) is watched again. Not thread-safe: one thread waits on it.
class FolderWatcher {
public:
    FolderWatcher() = default;
    ~FolderWatcher();
    FolderWatcher(const FolderWatcher&) = delete;
    FolderWatcher& operator=(const FolderWatcher&) = delete;

    /// Starts watching `dir` (which must exist). False with a message naming the folder otherwise.
    bool open(const std::filesystem::path& dir, std::string& error);
    /// Waits up to `timeout_ms` (0 = do not wait) for changes and appends them to `out`, in order. Returns
    /// false only when the watcher is broken (not opened, the kernel queue failed); a timeout returns true
    /// with nothing appended.
    bool wait(int timeout_ms, std::vector<FolderEvent>& out);
    /// The inotify descriptor, for callers that poll several sources.
    int fd() const { return fd_; }

private:
    void add_tree(const std::filesystem::path& rel);
    void rewatch_root();
    int fd_ = -1;
    std::filesystem::path dir_;
    int parent_wd_ = -1;
    std::map<int, std::filesystem::path> dirs_;  // watch descriptor -> folder relative to dir_
};

struct WatchOptions {
    int poll_ms = 200;           ///< how often `stop` and the timeout are checked while nothing changes
    int settle_ms = 100;         ///< after a change, wait until the folder is quiet this long
    int max_renders = 0;         ///< stop after this many renders, the first included (0 = no limit)
    double timeout_s = 0;        ///< stop after this many seconds (0 = no limit)
    std::function<bool()> stop;  ///< optional: checked between waits; true stops the loop
};

struct WatchResult {
    int renders = 0;         ///< render calls made (successful or not)
    int failures = 0;        ///< render calls that returned false
    bool timed_out = false;  ///< stopped by timeout_s
    std::string error;       ///< set when the folder could not be watched (then renders == 1 at most)
};

/// Renders once, then again each time a file under `dir` is added, removed or modified (one render per
/// burst of changes), until a limit is reached. `render(index)` (0-based) returns false on failure; the loop
/// keeps watching after a failure (an artist mid-save gets a preview again on the next save).
WatchResult watch_folder(const std::filesystem::path& dir, const WatchOptions& o,
                         const std::function<bool(int index)>& render);

}  // namespace matgraph
