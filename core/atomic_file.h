// matgraph — core/atomic_file.h
// The one way matgraph writes a file or a folder: into a temporary sibling, every write and the close
// checked, flushed to disk, then renamed into place. A failure leaves the previous file untouched, removes
// the temporary and says which path failed and why (the OS's words: "No space left on device").
#pragma once

#include <cstddef>
#include <filesystem>
#include <functional>
#include <string>
#include <string_view>

namespace matgraph::core {

/// A failure the writer can be told to simulate, so tests can prove that a full disk is reported and the
/// previous file survives without filling a real disk.
enum class WriteFault {
    none,
    enospc_at_write,  ///< the first write() of the data fails with ENOSPC
    enospc_at_close,  ///< the data is written but fsync()/close() fail with ENOSPC (delayed allocation)
};

/// Sets the simulated failure for every later write in this process; WriteFault::none hands the choice
/// back to the environment variable MATGRAPH_WRITE_FAULT: "write" or "close" (read at each write, so a test
/// can set it for a child process), unset for no fault.
void set_write_fault(WriteFault fault);
/// The fault in effect now (the one set, else the environment's).
WriteFault write_fault();

/// How a file is written.
struct AtomicWriteOptions {
    /// fsync the file and its folder before and after the rename. Off only for scratch files whose loss on
    /// a power cut costs nothing.
    bool durable = true;
    /// Create missing parent folders.
    bool create_parents = true;
};

/// Writes `bytes` to `file` atomically. On failure returns false with `error` naming `file` and the OS's
/// reason; the old `file`, if any, is unchanged and no temporary is left.
bool write_file_atomic(const std::filesystem::path& file, std::string_view bytes, std::string& error,
                       const AtomicWriteOptions& options = {});

/// Atomic write for encoders that insist on writing a path themselves: `produce` writes the temporary
/// sibling it is given (same extension as `file`, so format detection by name works) and returns false with
/// its own message on failure. The temporary is then flushed, checked and renamed like write_file_atomic's.
/// Prefer write_file_atomic with bytes encoded in memory: there every write() is checked by this code.
bool write_file_atomic_via(const std::filesystem::path& file,
                           const std::function<bool(const std::filesystem::path& tmp, std::string& error)>& produce,
                           std::string& error, const AtomicWriteOptions& options = {});

/// Writes a folder atomically: `produce` fills the empty temporary sibling folder it is given (writing its
/// files with write_file_atomic or plain writes: the folder is not visible until done), then the old
/// folder, if any, moves aside to an `.old-` sibling, the new one takes its name and the old one is removed.
/// On failure the old folder keeps its name and content and the temporary is removed.
bool write_folder_atomic(const std::filesystem::path& dir,
                         const std::function<bool(const std::filesystem::path& tmp_dir, std::string& error)>& produce,
                         std::string& error);

/// Removes the temporaries (`.NAME.tmp-PID-…`, `.NAME.old-PID-…`, and the older `NAME.tmp-PID-…` /
/// `NAME.old-PID-…` form) that a killed save of `target` left beside it. A sibling whose PID is a live
/// process (possibly another save in progress) is kept. Returns how many were removed. Every writer above
/// calls it for its own target, so stale temporaries disappear at the next save.
std::size_t remove_stale_siblings(const std::filesystem::path& target);

/// The name of a fresh temporary sibling of `target` (hidden, holding this process's id, `tag` "tmp" or
/// "old", keeping `target`'s extension for "tmp").
std::filesystem::path temporary_sibling(const std::filesystem::path& target, std::string_view tag);

}  // namespace matgraph::core
