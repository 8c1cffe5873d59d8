// matgraph — core/atomic_file.cpp: temporary sibling, checked writes, fsync, rename.
#include "core/atomic_file.h"

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <system_error>

#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

namespace matgraph::core {

namespace fs = std::filesystem;

namespace {

// -1: not set by a call, the environment decides.
std::atomic<int> g_fault{-1};

std::string quoted(const fs::path& p) { return "'" + p.string() + "'"; }

std::string os_reason(int err) { return std::strerror(err); }

fs::path parent_of(const fs::path& file) { return file.has_parent_path() ? file.parent_path() : fs::path("."); }

// Flushes a folder's entry list: without it a rename can be lost on a power cut even after the file's own
// fsync. Failures are ignored: some file systems refuse fsync on a folder, and the data itself is safe.
void sync_folder(const fs::path& dir) {
    const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY);
    if (fd >= 0) {
        ::fsync(fd);
        ::close(fd);
    }
}

bool make_parents(const fs::path& file, const AtomicWriteOptions& options, std::string& error) {
    if (!options.create_parents || !file.has_parent_path()) return true;
    std::error_code ec;
    fs::create_directories(file.parent_path(), ec);
    if (ec) return error = "cannot create the folder " + quoted(file.parent_path()) + ": " + ec.message(), false;
    return true;
}

// Writes all of `bytes` to fd, retrying short writes and EINTR. Returns 0 or the errno.
int write_all(int fd, std::string_view bytes) {
    if (write_fault() == WriteFault::enospc_at_write) return ENOSPC;
    const char* p = bytes.data();
    size_t left = bytes.size();
    while (left > 0) {
        const ssize_t n = ::write(fd, p, left);
        if (n < 0) {
            if (errno == EINTR) continue;
            return errno;
        }
        if (n == 0) return EIO;
        p += n;
        left -= size_t(n);
    }
    return 0;
}

// fsync (when durable) and close, both checked. Returns 0 or the errno of the first failure.
int finish(int fd, bool durable) {
    int err = 0;
    if (write_fault() == WriteFault::enospc_at_close) err = ENOSPC;
    if (!err && durable && ::fsync(fd) != 0) err = errno;
    if (::close(fd) != 0 && !err && errno != EINTR) err = errno;
    return err;
}

// Gives the new file the old one's permission bits, so a rewrite does not silently change them.
void keep_mode(int fd, const fs::path& file) {
    struct stat st {};
    if (::stat(file.c_str(), &st) == 0) ::fchmod(fd, st.st_mode & 07777);
}

bool move_into_place(const fs::path& tmp, const fs::path& file, const AtomicWriteOptions& options, std::string& error) {
    if (::rename(tmp.c_str(), file.c_str()) != 0) {
        const int err = errno;
        ::unlink(tmp.c_str());
        error = "cannot write " + quoted(file) + ": cannot move the finished file into place: " + os_reason(err);
        return false;
    }
    if (options.durable) sync_folder(parent_of(file));
    return true;
}

// Parses the PID that follows `prefix` in `name`; 0 when there is none.
long pid_after(const std::string& name, const std::string& prefix) {
    if (name.size() <= prefix.size() || name.compare(0, prefix.size(), prefix) != 0) return 0;
    long pid = 0;
    for (size_t i = prefix.size(); i < name.size() && name[i] >= '0' && name[i] <= '9'; ++i) {
        pid = pid * 10 + (name[i] - '0');
        if (pid > 1L << 30) return 0;
    }
    return pid;
}

bool process_alive(long pid) { return pid == long(::getpid()) || ::kill(pid_t(pid), 0) == 0 || errno == EPERM; }

}  // namespace

void set_write_fault(WriteFault fault) { g_fault.store(fault == WriteFault::none ? -1 : int(fault)); }

WriteFault write_fault() {
    const int set = g_fault.load();
    if (set >= 0) return WriteFault(set);
    const char* env = std::getenv("MATGRAPH_WRITE_FAULT");
    if (!env) return WriteFault::none;
    if (std::strcmp(env, "write") == 0) return WriteFault::enospc_at_write;
    if (std::strcmp(env, "close") == 0) return WriteFault::enospc_at_close;
    return WriteFault::none;
}

fs::path temporary_sibling(const fs::path& target, std::string_view tag) {
    static std::atomic<unsigned> counter{0};
    fs::path name = target.filename();
    if (name.empty()) name = target.parent_path().filename();  // "dir/" names the folder "dir"
    char suffix[48];
    std::snprintf(suffix, sizeof suffix, "%ld-%u", long(::getpid()), counter++);
    std::string s = "." + name.string() + "." + std::string(tag) + "-" + suffix;
    if (tag == "tmp") s += name.extension().string();
    return parent_of(target.filename().empty() ? target.parent_path() : target) / s;
}

bool write_file_atomic(const fs::path& file, std::string_view bytes, std::string& error,
                       const AtomicWriteOptions& options) {
    if (!make_parents(file, options, error)) return false;
    remove_stale_siblings(file);
    const fs::path tmp = temporary_sibling(file, "tmp");
    const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd < 0) {
        error = "cannot write " + quoted(file) + ": " + os_reason(errno);
        return false;
    }
    keep_mode(fd, file);
    int err = write_all(fd, bytes);
    if (err) {
        ::close(fd);
    } else {
        err = finish(fd, options.durable);
    }
    if (err) {
        ::unlink(tmp.c_str());
        error = "cannot write " + quoted(file) + ": " + os_reason(err);
        return false;
    }
    return move_into_place(tmp, file, options, error);
}

bool write_file_atomic_via(const fs::path& file, const std::function<bool(const fs::path&, std::string&)>& produce,
                           std::string& error, const AtomicWriteOptions& options) {
    if (!make_parents(file, options, error)) return false;
    remove_stale_siblings(file);
    const fs::path tmp = temporary_sibling(file, "tmp");
    std::string why;
    std::error_code ec;
    const bool produced = produce(tmp, why);
    if (!produced || write_fault() == WriteFault::enospc_at_write) {
        fs::remove(tmp, ec);
        error = "cannot write " + quoted(file) + ": " + (produced ? os_reason(ENOSPC) : why);
        return false;
    }
    const int fd = ::open(tmp.c_str(), O_RDWR | O_CLOEXEC);
    const int err = fd < 0 ? errno : finish(fd, options.durable);
    if (err) {
        fs::remove(tmp, ec);
        error = "cannot write " + quoted(file) + ": " + os_reason(err);
        return false;
    }
    return move_into_place(tmp, file, options, error);
}

bool write_folder_atomic(const fs::path& dir_in, const std::function<bool(const fs::path&, std::string&)>& produce,
                         std::string& error) {
    const fs::path dir = dir_in.filename().empty() ? dir_in.parent_path() : dir_in;
    std::error_code ec;
    const fs::path parent = parent_of(dir);
    fs::create_directories(parent, ec);
    if (ec) return error = "cannot create the folder " + quoted(parent) + ": " + ec.message(), false;
    remove_stale_siblings(dir);
    const fs::path tmp = temporary_sibling(dir, "tmp");
    if (!fs::create_directory(tmp, ec)) {
        error = "cannot write " + quoted(dir) + ": cannot create " + quoted(tmp) + ": " + ec.message();
        return false;
    }
    auto abandon = [&](const std::string& msg) {
        std::error_code ignored;
        fs::remove_all(tmp, ignored);
        error = msg;
        return false;
    };
    std::string why;
    if (!produce(tmp, why)) return abandon("cannot write " + quoted(dir) + ": " + why);
    sync_folder(tmp);
    if (!fs::exists(dir, ec)) {
        if (::rename(tmp.c_str(), dir.c_str()) != 0)
            return abandon("cannot write " + quoted(dir) + ": cannot move the new folder into place: " + os_reason(errno));
        sync_folder(parent);
        return true;
    }
    // One atomic exchange where the file system offers it: readers see the old folder or the new one.
    if (::renameat2(AT_FDCWD, tmp.c_str(), AT_FDCWD, dir.c_str(), RENAME_EXCHANGE) == 0) {
        sync_folder(parent);
        fs::remove_all(tmp, ec);  // now holds the old folder
        return true;
    }
    // Otherwise two renames; a crash between them leaves the old folder as an `.old-` sibling, which the
    // next save removes (remove_stale_siblings).
    const fs::path old = temporary_sibling(dir, "old");
    if (::rename(dir.c_str(), old.c_str()) != 0)
        return abandon("cannot write " + quoted(dir) + ": cannot move the old folder aside: " + os_reason(errno));
    if (::rename(tmp.c_str(), dir.c_str()) != 0) {
        const int err = errno;
        ::rename(old.c_str(), dir.c_str());
        return abandon("cannot write " + quoted(dir) + ": cannot move the new folder into place: " + os_reason(err));
    }
    sync_folder(parent);
    fs::remove_all(old, ec);
    return true;
}

std::size_t remove_stale_siblings(const fs::path& target_in) {
    const fs::path target = target_in.filename().empty() ? target_in.parent_path() : target_in;
    const std::string name = target.filename().string();
    if (name.empty()) return 0;
    const std::string prefixes[] = {"." + name + ".tmp-", "." + name + ".old-", name + ".tmp-", name + ".old-"};
    std::error_code ec;
    std::size_t removed = 0;
    for (fs::directory_iterator it(parent_of(target), ec), end; !ec && it != end; it.increment(ec)) {
        const std::string entry = it->path().filename().string();
        for (const std::string& prefix : prefixes) {
            const long pid = pid_after(entry, prefix);
            if (pid <= 0 || process_alive(pid)) continue;
            std::error_code rm;
            if (fs::remove_all(it->path(), rm) > 0 && !rm) ++removed;
            break;
        }
    }
    return removed;
}

}  // namespace matgraph::core
