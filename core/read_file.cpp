// matgraph — core/read_file.cpp
#include "core/read_file.h"

#include <cerrno>
#include <cstring>
#include <fstream>
#include <system_error>

namespace matgraph::core {

bool read_file_text(const std::filesystem::path& file, std::string& bytes, std::string& error,
                    std::uintmax_t max_bytes) {
    std::string name = "'";  // built in steps: "'" + string + "'" trips GCC 12's false -Wrestrict
    name += file.string();
    name += '\'';
    std::error_code ec;
    if (std::filesystem::is_directory(file, ec)) return (error = name + ": is a folder, not a file"), false;
    const std::uintmax_t size = std::filesystem::file_size(file, ec);
    // The size is checked before reading (a huge file is never loaded) and the read stops one byte past the
    // bound (a pipe, /dev/zero or a /proc file report no size).
    if (!ec && size > max_bytes)
        return (error = name + ": " + std::to_string(size) + " bytes, more than the " +
                        std::to_string(max_bytes) + "-byte limit"),
               false;
    errno = 0;
    std::ifstream in(file, std::ios::binary);
    if (!in)
        return (error =
                    name + ": cannot open the file: " + (errno ? std::strerror(errno) : "unknown reason")),
               false;
    bytes.clear();
    if (!ec && size > 0) bytes.reserve(size_t(size));
    char chunk[1 << 16];
    while (in) {
        in.read(chunk, sizeof chunk);
        bytes.append(chunk, size_t(in.gcount()));
        if (bytes.size() > max_bytes)
            return (error = name + ": more than the " + std::to_string(max_bytes) + "-byte limit"), false;
    }
    if (in.bad()) return (error = name + ": cannot read the file"), false;
    return true;
}

}  // namespace matgraph::core
