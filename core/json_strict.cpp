// matgraph — core/json_strict.cpp: nlohmann's SAX parser with a DOM builder that rejects duplicate keys.
#include "core/json_strict.h"

#include <unordered_set>
#include <vector>

#include "core/read_file.h"

namespace matgraph::core {

namespace {

// An input iterator over the text that publishes how far the parser has read, so that an event (which
// nlohmann's SAX interface reports without a position) can be located.
struct TrackingIterator {
    using iterator_category = std::input_iterator_tag;
    using value_type = char;
    using difference_type = std::ptrdiff_t;
    using pointer = const char*;
    using reference = const char&;
    const char* p = nullptr;
    const char** read_to = nullptr;

    reference operator*() const { return *p; }
    TrackingIterator& operator++() {
        *read_to = ++p;
        return *this;
    }
    TrackingIterator operator++(int) {
        TrackingIterator old = *this;
        ++*this;
        return old;
    }
    bool operator==(const TrackingIterator& o) const { return p == o.p; }
    bool operator!=(const TrackingIterator& o) const { return p != o.p; }
};

std::string line_column(std::string_view text, size_t offset) {
    size_t line = 1, col = 1;
    for (size_t i = 0; i < offset && i < text.size(); ++i) {
        if (text[i] == '\n') line++, col = 1;
        else col++;
    }
    return "line " + std::to_string(line) + ", column " + std::to_string(col);
}

// Builds the DOM like json::parse, keeping per open object the keys seen so far. `Json` is nlohmann::json or
// nlohmann::ordered_json (graph files keep their key order).
template <class Json>
class StrictBuilder {
public:
    using json = Json;
    StrictBuilder(std::string_view text, const char** read_to, const JsonLimits& limits, json& root)
        : text_(text), read_to_(read_to), limits_(limits), root_(root) {}

    std::string error;

    bool null() { return put(nullptr); }
    bool boolean(bool v) { return put(v); }
    bool number_integer(json::number_integer_t v) { return put(v); }
    bool number_unsigned(json::number_unsigned_t v) { return put(v); }
    bool number_float(json::number_float_t v, const std::string&) { return put(v); }
    bool string(std::string& v) { return put(std::move(v)); }
    bool binary(json::binary_t& v) { return put(json::binary(std::move(v))); }
    bool start_object(std::size_t) { return open(json::object()); }
    bool start_array(std::size_t) { return open(json::array()); }
    bool end_object() { return close(); }
    bool end_array() { return close(); }
    bool key(std::string& k) {
        if (!keys_.back().insert(k).second) {
            error = where_key() + ": duplicate key \"" + k + "\" (a JSON object may name each key once)";
            return false;
        }
        key_ = std::move(k);
        return true;
    }
    bool parse_error(std::size_t, const std::string&, const json::exception& e) {
        // nlohmann's message already says "line L, column C"; drop its "[json.exception...] " tag.
        std::string what = e.what();
        const size_t tag = what.find("] ");
        error = tag == std::string::npos ? what : what.substr(tag + 2);
        return false;
    }

private:
    // The key just read ends at the parser's position (its closing quote); its opening quote is the
    // previous unescaped quote.
    std::string where_key() const {
        size_t end = size_t(*read_to_ - text_.data());
        size_t start = end >= 2 ? end - 2 : 0;
        while (start > 0) {
            if (text_[start] == '"') {
                size_t bs = 0;
                while (start > bs && text_[start - 1 - bs] == '\\') ++bs;
                if (bs % 2 == 0) break;
            }
            --start;
        }
        return line_column(text_, start);
    }

    json* slot() {
        if (stack_.empty()) return &root_;
        json& top = *stack_.back();
        if (top.is_array()) {
            top.push_back(nullptr);
            return &top.back();
        }
        return &top[key_];
    }
    template <class V>
    bool put(V&& v) {
        *slot() = json(std::forward<V>(v));
        return true;
    }
    bool open(json container) {
        if (int(stack_.size()) >= limits_.max_depth) {
            error = line_column(text_, size_t(*read_to_ - text_.data())) + ": nested deeper than " +
                    std::to_string(limits_.max_depth) + " levels";
            return false;
        }
        const bool is_object = container.is_object();
        json* s = slot();
        *s = std::move(container);
        stack_.push_back(s);
        if (is_object) keys_.emplace_back();
        return true;
    }
    bool close() {
        if (stack_.back()->is_object()) keys_.pop_back();
        stack_.pop_back();
        return true;
    }

    std::string_view text_;
    const char** read_to_;
    const JsonLimits& limits_;
    json& root_;
    std::vector<json*> stack_;
    std::vector<std::unordered_set<std::string>> keys_;
    std::string key_;
};

template <class Json>
bool parse_strict(std::string_view text, Json& out, std::string& error, const JsonLimits& limits) {
    if (text.size() > limits.max_bytes) {
        error = std::to_string(text.size()) + " bytes, more than the " + std::to_string(limits.max_bytes) +
                "-byte limit of a JSON file";
        return false;
    }
    const char* read_to = text.data();
    TrackingIterator first{text.data(), &read_to}, last{text.data() + text.size(), &read_to};
    out = Json();
    StrictBuilder<Json> builder(text, &read_to, limits, out);
    const bool ok = Json::sax_parse(first, last, &builder, nlohmann::json::input_format_t::json, true,
                                    limits.allow_comments);
    if (!ok) error = builder.error.empty() ? "invalid JSON" : builder.error;
    return ok;
}

}  // namespace

bool parse_json_strict(std::string_view text, nlohmann::json& out, std::string& error, const JsonLimits& limits) {
    return parse_strict(text, out, error, limits);
}

bool parse_json_strict(std::string_view text, nlohmann::ordered_json& out, std::string& error,
                       const JsonLimits& limits) {
    return parse_strict(text, out, error, limits);
}

bool read_json_file_strict(const std::filesystem::path& file, nlohmann::json& out, std::string& error,
                           const JsonLimits& limits) {
    std::string text;
    if (!read_file_text(file, text, error, limits.max_bytes)) return false;
    if (!parse_json_strict(text, out, error, limits))
        return (error = "'" + file.string() + "': " + error), false;
    return true;
}

}  // namespace matgraph::core
