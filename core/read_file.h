// matgraph — core/read_file.h
// The one way matgraph reads a whole file into memory: a folder, a missing or unreadable file and a file
// over the caller's size bound are errors that name the file, checked before and after the read.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

namespace matgraph::core {

/// The bound read_file_text() applies unless told otherwise: no text file matgraph reads is near it.
inline constexpr std::uintmax_t kMaxTextFileBytes = std::uintmax_t(64) << 20;

/// Reads all of `file` into `bytes` (binary: no newline translation). False with `error` =
/// "'FILE': is a folder, not a file" / "cannot open the file: REASON" / "N bytes, more than the M-byte
/// limit" / "cannot read the file"; `bytes` is unspecified then.
bool read_file_text(const std::filesystem::path& file, std::string& bytes, std::string& error,
                    std::uintmax_t max_bytes = kMaxTextFileBytes);

}  // namespace matgraph::core
