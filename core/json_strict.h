// matgraph — core/json_strict.h
// JSON as matgraph reads its own files: a duplicated key is an error with its line and column (a plain
// parser silently keeps the last one), and size and nesting are bounded before anything large is built.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

namespace matgraph::core {

/// Limits of parse_json_strict.
struct JsonLimits {
    std::uintmax_t max_bytes = std::uintmax_t(64) << 20;  ///< larger files are refused unread
    int max_depth = 256;                                  ///< nested objects/arrays
    bool allow_comments = false;                          ///< accept // and /* */ comments (graph files)
};

/// Parses `text` into `out`. False with `error` = "line L, column C: ..." on a syntax error, a key that
/// appears twice in one object (the second occurrence is located), nesting deeper than the limit, or a
/// text larger than the limit. `out` is unspecified on failure.
bool parse_json_strict(std::string_view text, nlohmann::json& out, std::string& error, const JsonLimits& limits = {});
/// The same into an ordered_json, which keeps the keys in the order of the text.
bool parse_json_strict(std::string_view text, nlohmann::ordered_json& out, std::string& error,
                       const JsonLimits& limits = {});

/// Reads and parses `file` with parse_json_strict. False with `error` = "'FILE': ..." when the file cannot
/// be read, is larger than the limit, or does not parse.
bool read_json_file_strict(const std::filesystem::path& file, nlohmann::json& out, std::string& error,
                           const JsonLimits& limits = {});

}  // namespace matgraph::core
