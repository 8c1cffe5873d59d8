// matgraph — core/watch.cpp
#include "core/watch.h"

#include <poll.h>
#include <sys/inotify.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>

namespace matgraph {
namespace fs = std::filesystem;

namespace {
constexpr uint32_t kTreeMask = IN_MODIFY | IN_CLOSE_WRITE | IN_CREATE | IN_DELETE | IN_MOVED_FROM | IN_MOVED_TO |
                               IN_ATTRIB | IN_DELETE_SELF | IN_MOVE_SELF;
// The parent is watched only for the folder's own name being renamed or created into place.
constexpr uint32_t kParentMask = IN_MOVED_TO | IN_CREATE | IN_ONLYDIR;
}  // namespace

FolderWatcher::~FolderWatcher() {
    if (fd_ >= 0) ::close(fd_);
}

bool FolderWatcher::open(const fs::path& dir, std::string& error) {
    std::error_code ec;
    if (!fs::is_directory(dir, ec)) return (error = "cannot watch '" + dir.string() + "': not a folder"), false;
    if (fd_ >= 0) ::close(fd_);
    dirs_.clear();
    fd_ = inotify_init1(IN_NONBLOCK | IN_CLOEXEC);
    if (fd_ < 0) return (error = "cannot watch '" + dir.string() + "': " + std::strerror(errno)), false;
    dir_ = fs::absolute(dir, ec).lexically_normal();
    if (dir_.filename().empty()) dir_ = dir_.parent_path();
    parent_wd_ = inotify_add_watch(fd_, dir_.parent_path().c_str(), kParentMask);
    add_tree({});
    if (dirs_.empty()) return (error = "cannot watch '" + dir.string() + "': " + std::strerror(errno)), false;
    return true;
}

void FolderWatcher::add_tree(const fs::path& rel) {
    const fs::path abs = rel.empty() ? dir_ : dir_ / rel;
    const int wd = inotify_add_watch(fd_, abs.c_str(), kTreeMask | IN_ONLYDIR);
    if (wd < 0) return;  // vanished already: its parent's event tells the caller
    dirs_[wd] = rel;
    std::error_code ec;
    for (fs::directory_iterator it(abs, ec), end; !ec && it != end; it.increment(ec)) {
        std::error_code e2;
        if (it->is_directory(e2) && !it->is_symlink(e2)) add_tree(rel / it->path().filename());
    }
}

void FolderWatcher::rewatch_root() {
    // The old tree's watches die with its inodes (IN_IGNORED); the new tree gets fresh ones.
    for (const auto& [wd, rel] : dirs_) inotify_rm_watch(fd_, wd);
    dirs_.clear();
    add_tree({});
}

bool FolderWatcher::wait(int timeout_ms, std::vector<FolderEvent>& out) {
    if (fd_ < 0) return false;
    pollfd p{fd_, POLLIN, 0};
    const int r = ::poll(&p, 1, std::max(0, timeout_ms));
    if (r < 0) return errno == EINTR;  // a signal: the caller checks its stop flag and waits again
    if (r == 0) return true;
    alignas(inotify_event) char buf[16384];
    for (;;) {
        const ssize_t n = ::read(fd_, buf, sizeof buf);
        if (n < 0) return errno == EAGAIN || errno == EINTR;
        if (n == 0) return true;
        for (ssize_t off = 0; off < n;) {
            const auto* e = reinterpret_cast<const inotify_event*>(buf + off);
            off += ssize_t(sizeof(inotify_event) + e->len);
            const std::string name = e->len ? std::string(e->name) : std::string();
            if (e->mask & IN_Q_OVERFLOW) {
                out.push_back({{}, true});  // events were lost: everything may have changed
                continue;
            }
            if (e->wd == parent_wd_) {
                if (name == dir_.filename().string()) {
                    rewatch_root();
                    out.push_back({{}, true});
                }
                continue;
            }
            const auto it = dirs_.find(e->wd);
            if (it == dirs_.end()) continue;
            if (e->mask & IN_IGNORED) {
                dirs_.erase(it);
                continue;
            }
            if (e->mask & (IN_DELETE_SELF | IN_MOVE_SELF)) {
                if (it->second.empty()) out.push_back({{}, false});  // the folder is being replaced
                continue;
            }
            const fs::path rel = it->second / name;
            if ((e->mask & IN_ISDIR) && (e->mask & (IN_CREATE | IN_MOVED_TO))) add_tree(rel);
            const bool complete = (e->mask & (IN_CLOSE_WRITE | IN_MOVED_TO | IN_MOVED_FROM | IN_DELETE)) != 0;
            out.push_back({rel, complete});
        }
    }
}

WatchResult watch_folder(const fs::path& dir, const WatchOptions& o, const std::function<bool(int index)>& render) {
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
    auto wait_ms = [&](int ms) {
        if (o.timeout_s <= 0) return ms;
        const double left = o.timeout_s - std::chrono::duration<double>(clock::now() - start).count();
        return std::clamp(int(left * 1000.0) + 1, 0, ms);
    };
    auto do_render = [&] {
        if (!render(res.renders)) ++res.failures;
        ++res.renders;
        return o.max_renders > 0 && res.renders >= o.max_renders;
    };
    FolderWatcher w;
    const bool watching = w.open(dir, res.error);  // before the first render: its changes count
    if (do_render() || !watching) return res;
    std::vector<FolderEvent> events;
    while (!expired()) {
        events.clear();
        if (!w.wait(wait_ms(std::max(1, o.poll_ms)), events)) return (res.error = "the folder watch failed"), res;
        if (events.empty()) continue;
        // A save writes several files (or swaps the folder): wait until it is quiet, then render once.
        for (;;) {
            events.clear();
            if (!w.wait(std::max(0, o.settle_ms), events)) return (res.error = "the folder watch failed"), res;
            if (events.empty()) break;
            if (expired()) return res;
        }
        if (do_render()) return res;
    }
    return res;
}

}  // namespace matgraph
