// matgraph — render/material_io.cpp: the material folder (material.json + one image per map), written
// atomically; its colour maps go through the exact sRGB curve of core/color.h.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <map>
#include <mutex>
#include <variant>

#include <sys/stat.h>

#include <OpenImageIO/imageio.h>
#include <tbb/parallel_for.h>

#include "core/atomic_file.h"
#include "core/color.h"
#include "core/json_strict.h"
#include "core/read_file.h"
#include "render/image_file.h"
#include "render/material.h"
#include "render/rotation.h"

namespace matgraph::render {

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

// ---------------------------------------------------------------------------------------------------------
// Pixels

struct Pixels {
    int w = 0, h = 0, c = 0;
    std::vector<float> px;
};

Pixels pixels_of(const OIIO::ImageBuf& img) {
    Pixels p;
    p.w = img.spec().width, p.h = img.spec().height, p.c = img.spec().nchannels;
    p.px.resize(size_t(p.w) * p.h * p.c);
    img.get_pixels(img.roi(), OIIO::TypeDesc::FLOAT, p.px.data());
    return p;
}

ImagePtr image_of(const Pixels& p) {
    auto img = std::make_shared<OIIO::ImageBuf>(OIIO::ImageSpec(p.w, p.h, p.c, OIIO::TypeDesc::FLOAT));
    img->set_pixels(img->roi(), OIIO::TypeDesc::FLOAT, p.px.data());
    return img;
}

bool in_unit_range(const std::vector<float>& v) {
    return std::all_of(v.begin(), v.end(), [](float x) { return x >= 0.0f && x <= 1.0f; });
}

// Writes p as PNG (quantised to 8 or 16 bits, values already in [0,1]) or as float EXR, through the one
// atomic image writer (checked writes, fsync).
bool write_image(const fs::path& file, const Pixels& p, bool png, bool sixteen, bool srgb_tag, std::string& error) {
    const OIIO::TypeDesc type = png ? (sixteen ? OIIO::TypeDesc::UINT16 : OIIO::TypeDesc::UINT8) : OIIO::TypeDesc::FLOAT;
    OIIO::ImageSpec spec(p.w, p.h, p.c, type);
    if (png && srgb_tag) spec.attribute("oiio:ColorSpace", "sRGB");
    if (!png) spec.attribute("compression", "zip");
    if (png && sixteen) {
        std::vector<uint16_t> q(p.px.size());
        for (size_t i = 0; i < q.size(); ++i) q[i] = uint16_t(std::lround(std::clamp(p.px[i], 0.f, 1.f) * 65535.0));
        return write_image_file(file, spec, OIIO::TypeDesc::UINT16, q.data(), error);
    }
    if (png) {
        std::vector<uint8_t> q(p.px.size());
        for (size_t i = 0; i < q.size(); ++i) q[i] = uint8_t(std::lround(std::clamp(p.px[i], 0.f, 1.f) * 255.0));
        return write_image_file(file, spec, OIIO::TypeDesc::UINT8, q.data(), error);
    }
    return write_image_file(file, spec, OIIO::TypeDesc::FLOAT, p.px.data(), error);
}

bool read_image(const fs::path& file, Pixels& p, std::string& error) {
    OIIO::ImageSpec config;
    config.attribute("oiio:UnassociatedAlpha", 1);  // data in an alpha channel must not be premultiplied
    auto in = OIIO::ImageInput::open(file.string(), &config);
    if (!in) {
        error = "cannot read '" + file.string() + "': " + OIIO::geterror();
        return false;
    }
    const auto& spec = in->spec();
    if (!check_image_spec(file, spec, error)) return false;
    p.w = spec.width, p.h = spec.height, p.c = spec.nchannels;
    p.px.resize(size_t(p.w) * p.h * p.c);
    if (p.w <= 0 || p.h <= 0 || p.c <= 0 || !in->read_image(0, 0, 0, p.c, OIIO::TypeDesc::FLOAT, p.px.data())) {
        error = "cannot read the pixels of '" + file.string() + "': " + in->geterror();
        return false;
    }
    in->close();
    for (float v : p.px)
        if (!std::isfinite(v)) {
            error = "'" + file.string() + "' holds NaN/Inf values";
            return false;
        }
    return true;
}

}  // namespace

// ---------------------------------------------------------------------------------------------------------
// MaterialFileCache

struct MaterialFileCache::Impl {
    struct Identity {
        dev_t dev = 0;
        ino_t ino = 0;
        off_t size = 0;
        int64_t mtime_ns = 0, ctime_ns = 0;
        bool operator==(const Identity& o) const {
            return dev == o.dev && ino == o.ino && size == o.size && mtime_ns == o.mtime_ns && ctime_ns == o.ctime_ns;
        }
    };
    // What a file was made into: its decoded pixels (index maps, merged after) or, for every other map, the
    // converted Map, which then skips the conversions too (sRGB decode, hue to angle) and shares the
    // immutable image. Keyed by what and file, so one file read both ways keeps both.
    using Value = std::variant<Pixels, Map>;
    struct Entry {
        Identity id;
        Value value;
        uint64_t used = 0;
    };
    std::mutex mutex;
    std::map<std::string, Entry> entries;
    size_t max_entries;
    uint64_t clock = 0;
    size_t reads = 0, hits = 0;

    static bool identify(const fs::path& f, Identity& id) {
        struct stat st {};
        if (::stat(f.c_str(), &st) != 0) return false;
        id = {st.st_dev, st.st_ino, st.st_size, int64_t(st.st_mtim.tv_sec) * 1000000000 + st.st_mtim.tv_nsec,
              int64_t(st.st_ctim.tv_sec) * 1000000000 + st.st_ctim.tv_nsec};
        return true;
    }

    // `f` made into a T by `recipe`: from the cache while the file is unchanged, else by `make`, and then
    // kept. The identity is taken before `make` reads the file, so a file changed meanwhile is read again.
    template <class T, class Make>
    bool get(const fs::path& f, const std::string& recipe, T& out, Make&& make) {
        const std::string key = recipe + "\n" + f.string();
        Identity id;
        const bool known = identify(f, id);
        if (known) {
            std::lock_guard<std::mutex> lock(mutex);
            auto it = entries.find(key);
            if (it != entries.end() && it->second.id == id) {
                it->second.used = ++clock;
                out = std::get<T>(it->second.value);
                ++hits;
                return true;
            }
        }
        if (!make(out)) return false;
        std::lock_guard<std::mutex> lock(mutex);
        ++reads;
        if (!known) return true;
        if (entries.size() >= max_entries && !entries.count(key))
            entries.erase(std::min_element(entries.begin(), entries.end(), [](const auto& a, const auto& b) {
                return a.second.used < b.second.used;
            }));
        entries[key] = Entry{id, out, ++clock};
        return true;
    }
};

MaterialFileCache::MaterialFileCache(size_t max_files) : impl_(std::make_unique<Impl>()) {
    impl_->max_entries = std::max<size_t>(1, max_files);
}
MaterialFileCache::~MaterialFileCache() = default;
size_t MaterialFileCache::reads() const {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    return impl_->reads;
}
size_t MaterialFileCache::hits() const {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    return impl_->hits;
}

namespace {

// Channel subset / expansion: first `c` channels; a grey (or grey + alpha) image fills every channel.
Pixels take_channels(const Pixels& in, int c) {
    if (in.c == c) return in;
    Pixels out;
    out.w = in.w, out.h = in.h, out.c = c;
    out.px.resize(size_t(in.w) * in.h * c);
    for (size_t i = 0; i < size_t(in.w) * in.h; ++i)
        for (int k = 0; k < c; ++k) out.px[i * c + k] = in.px[i * in.c + (in.c <= 2 ? 0 : std::min(k, in.c - 1))];
    return out;
}

// ---------------------------------------------------------------------------------------------------------
// Saving

enum class Kind { colour, data, hue };

// Writes one map's files; the maps of a material are written by several Writers at once, sharing the count
// of files (the test hook's budget).
struct Writer {
    fs::path dir;
    const SaveOptions& opt;
    std::atomic<int>& files;
    std::string error;

    bool hook() {
        if (opt.fail_after_files < 0) return true;
        const int already = files.fetch_add(1);  // a slot taken for the file about to be written
        if (already >= opt.fail_after_files) {
            error = "save interrupted by the test hook after " + std::to_string(opt.fail_after_files) + " file(s)";
            return false;
        }
        return true;
    }

    // One map (image or constant) -> its manifest entry; images are written under `stem`.
    bool map(const Map& m, const std::string& stem, Kind kind, json& entry) {
        if (!m.image) {
            entry = json{{"constant", m.constant}};
            return true;
        }
        Pixels p = pixels_of(*m.image);
        if (kind == Kind::hue) {
            Pixels rgb;
            rgb.w = p.w, rgb.h = p.h, rgb.c = 3;
            rgb.px.resize(size_t(p.w) * p.h * 3);
            for (size_t i = 0; i < size_t(p.w) * p.h; ++i) {
                const auto c = rotation_to_rgb(p.px[i * p.c]);
                std::copy(c.begin(), c.end(), rgb.px.begin() + i * 3);
            }
            return write(stem, rgb, true, "hue", entry);
        }
        if (kind == Kind::colour) {
            if (!in_unit_range(p.px)) return write(stem, p, false, "linear", entry);
            srgb_encode(p.px.data(), p.px.size());
            return write(stem, p, true, "srgb", entry);
        }
        return write(stem, p, in_unit_range(p.px), "data", entry);
    }

    bool write(const std::string& stem, const Pixels& p, bool png, const char* encoding, json& entry) {
        if (!hook()) return false;
        const std::string name = stem + (png ? ".png" : ".exr");
        if (!write_image(dir / name, p, png, opt.sixteen_bit, std::string(encoding) == "srgb", error)) return false;
        entry = json{{"file", name}, {"encoding", encoding}};
        if (png)
            entry["bits"] = opt.sixteen_bit ? 16 : 8;
        else
            entry["bits"] = "float";
        return true;
    }

    // The index map, split into files of at most 3 channels (PNG has no 2- or 4-channel form without alpha).
    bool index(const Map& m, json& entry) {
        if (!m.image) {
            entry = json{{"constant", m.constant}};
            return true;
        }
        const Pixels all = pixels_of(*m.image);
        const bool png = in_unit_range(all.px);
        json files_json = json::array();
        for (int first = 0, part = 0; first < all.c; first += 3, ++part) {
            const int n = std::min(3, all.c - first);
            Pixels p;
            p.w = all.w, p.h = all.h, p.c = (n == 1) ? 1 : 3;
            p.px.assign(size_t(p.w) * p.h * p.c, 0.0f);
            for (size_t i = 0; i < size_t(p.w) * p.h; ++i)
                for (int k = 0; k < n; ++k) p.px[i * p.c + k] = all.px[i * all.c + first + k];
            json e;
            if (!write("index_" + std::to_string(part), p, png, "data", e)) return false;
            e["channels"] = n;
            files_json.push_back(e);
        }
        entry = json{{"files", files_json}, {"channels", all.c}};
        return true;
    }
};

json tilt_json(const TiltCurve& t) {
    json pts = json::array();
    for (const auto& [x, y] : t.points) pts.push_back({x, y});
    return json{{"points", pts}, {"interpolation", t.linear ? "linear" : "monotone"}};
}

// ---------------------------------------------------------------------------------------------------------
// Loading

struct Reader {
    fs::path dir;
    std::string error;
    MaterialFileCache::Impl* cache = nullptr;

    bool fail(const std::string& what, const std::string& msg) {
        error = (dir / "material.json").string() + ": " + what + ": " + msg;
        return false;
    }

    bool constant(const json& e, const std::string& what, int channels, Map& out) {
        if (!e["constant"].is_array()) return fail(what, "'constant' is not an array");
        std::vector<float> c;
        for (const auto& v : e["constant"]) {
            if (!v.is_number()) return fail(what, "'constant' holds a non-number");
            c.push_back(v.get<float>());
        }
        if (channels > 0 && int(c.size()) != channels)
            return fail(what, "constant has " + std::to_string(c.size()) + " value(s), expected " +
                                  std::to_string(channels));
        out = Map(std::move(c));
        return true;
    }

    // `pooled`: through the cache's decoded pixels (index maps; the other maps cache their converted Map).
    bool file(const json& e, const std::string& what, Pixels& p, std::string& encoding, bool pooled = true) {
        if (!e.contains("file") || !e["file"].is_string()) return fail(what, "needs 'file' or 'constant'");
        encoding = e.value("encoding", std::string("data"));
        const fs::path f = dir / e["file"].get<std::string>();
        const auto read = [&](Pixels& into) { return read_image(f, into, error); };
        if (!(cache && pooled ? cache->get(f, "pixels", p, read) : read(p))) {
            error = what + ": " + error;
            return false;
        }
        return true;
    }

    // Colour (3 channels), data (1 channel) and hue maps; file maps through the cache when there is one.
    bool map(const json& e, const std::string& what, Kind kind, Map& out) {
        if (!e.is_object()) return fail(what, "entry is not an object");
        if (e.contains("constant")) return constant(e, what, kind == Kind::colour ? 3 : 1, out);
        if (!cache || !e.contains("file") || !e["file"].is_string()) return decode_map(e, what, kind, out);
        const std::string recipe = "map " + std::to_string(int(kind)) + " " + e.value("encoding", std::string("data"));
        return cache->get(dir / e["file"].get<std::string>(), recipe, out,
                          [&](Map& into) { return decode_map(e, what, kind, into); });
    }

    bool decode_map(const json& e, const std::string& what, Kind kind, Map& out) {
        Pixels p;
        std::string enc;
        if (!file(e, what, p, enc, false)) return false;
        if (kind == Kind::hue || enc == "hue") {
            if (enc != "hue" && enc != "radians") return fail(what, "encoding '" + enc + "' for the rotation map");
            Pixels a;
            a.w = p.w, a.h = p.h, a.c = 1;
            a.px.resize(size_t(p.w) * p.h);
            for (size_t i = 0; i < a.px.size(); ++i) {
                const float* c = &p.px[i * p.c];
                a.px[i] = (enc == "radians" || p.c < 3) ? (enc == "radians" ? c[0] : 0.0f)
                                                        : rgb_to_rotation(c[0], c[1], c[2]);
            }
            out = Map(image_of(a));
            return true;
        }
        p = take_channels(p, kind == Kind::colour ? 3 : 1);
        if (enc == "srgb") {
            srgb_decode(p.px.data(), p.px.size());
        } else if (enc != "linear" && enc != "data") {
            return fail(what, "unknown encoding '" + enc + "'");
        }
        out = Map(image_of(p));
        return true;
    }

    bool index(const json& e, Map& out) {
        if (!e.is_object()) return fail("index", "entry is not an object");
        if (e.contains("constant")) return constant(e, "index", 0, out);
        if (!e.contains("files") || !e["files"].is_array() || e["files"].empty())
            return fail("index", "needs 'files' or 'constant'");
        Pixels all;
        std::vector<Pixels> parts;
        std::vector<int> counts;
        for (const auto& f : e["files"]) {
            Pixels p;
            std::string enc;
            if (!file(f, "index", p, enc)) return false;
            const int n = f.value("channels", p.c);
            if (n < 1 || n > p.c) return fail("index", "file '" + f.value("file", "") + "' has fewer channels than listed");
            if (!parts.empty() && (p.w != parts[0].w || p.h != parts[0].h))
                return fail("index", "index files differ in size");
            parts.push_back(std::move(p));
            counts.push_back(n);
        }
        all.w = parts[0].w, all.h = parts[0].h;
        for (int n : counts) all.c += n;
        all.px.resize(size_t(all.w) * all.h * all.c);
        for (size_t i = 0; i < size_t(all.w) * all.h; ++i) {
            int o = 0;
            for (size_t k = 0; k < parts.size(); ++k)
                for (int c = 0; c < counts[k]; ++c) all.px[i * all.c + o++] = parts[k].px[i * parts[k].c + c];
        }
        out = Map(image_of(all));
        return true;
    }
};

}  // namespace

bool save_material(const Material& m, const fs::path& dir_in, std::string& error, const SaveOptions& options) {
    const auto problems = m.validate();
    if (!problems.empty()) {
        error = "save_material '" + dir_in.string() + "': invalid material: " + problems.front();
        return false;
    }
    std::error_code ec;
    const fs::path dir = fs::absolute(dir_in, ec).lexically_normal();
    fs::path target = dir;
    if (target.filename().empty()) target = target.parent_path();  // "out/" -> "out"
    if (target.filename().empty()) {
        error = "save_material: '" + dir_in.string() + "' is not a folder name";
        return false;
    }
    if (fs::exists(target, ec)) {
        if (!fs::is_directory(target, ec)) {
            error = "save_material: '" + target.string() + "' exists and is not a folder";
            return false;
        }
        if (!fs::exists(target / "material.json", ec) && !fs::is_empty(target, ec)) {
            error = "save_material: '" + target.string() + "' is a non-empty folder without material.json; "
                    "refusing to replace it";
            return false;
        }
    }
    // The folder is built in a temporary sibling and swapped in whole (core::write_folder_atomic): a failed
    // save, a full disk included, leaves the old folder as it was.
    const bool ok = core::write_folder_atomic(target, [&](const fs::path& tmp, std::string& why) {
        // One job per map, written in parallel (each is a PNG or EXR encode, serial inside OIIO, and a whole
        // save is ~90% encoding), then put into material.json in a fixed order.
        struct Job {
            std::string name;
            const Map* map;
            Kind kind;
            bool is_index = false, is_specular = false;
            json entry{};
            std::string error{};
            bool written = false;
        };
        std::vector<Job> jobs = {{"height", &m.height, Kind::data},
                                 {"diffuse", &m.diffuse, Kind::colour},
                                 {"specular_mask", &m.specular_mask, Kind::data},
                                 {"fresnel", &m.fresnel, Kind::data}};
        if (m.index.image || !m.index.constant.empty()) jobs.push_back({"index", &m.index, Kind::data, true});
        jobs.push_back({"rotation", &m.rotation, Kind::hue});
        for (size_t k = 0; k < m.specular_maps.size(); ++k)
            jobs.push_back({"specular_" + std::to_string(k), &m.specular_maps[k], Kind::colour, false, true});
        std::atomic<int> files{0};
        tbb::parallel_for(size_t(0), jobs.size(), [&](size_t i) {
            Job& j = jobs[i];
            Writer w{tmp, options, files, {}};
            j.written = j.is_index ? w.index(*j.map, j.entry) : w.map(*j.map, j.name, j.kind, j.entry);
            j.error = w.error;
        });
        for (const Job& j : jobs)
            if (!j.written) return (why = "map '" + j.name + "': " + j.error), false;
        json maps = json::object();
        json spec = json::array();
        for (const Job& j : jobs) (j.is_specular ? spec.emplace_back() : maps[j.name]) = j.entry;
        maps["specular"] = spec;
        json doc = {{"matgraph_material", kMaterialFormatVersion},
                    {"maps", maps},
                    {"tilt", tilt_json(m.tilt)},
                    {"scalars",
                     {{"depth", m.depth}, {"specular_scale", m.specular_scale}, {"tiling", {m.tiling_u, m.tiling_v}}}},
                    {"provenance", m.provenance}};
        return core::write_file_atomic(tmp / "material.json", doc.dump(2) + "\n", why);
    }, error);
    if (!ok) error = "save_material: " + error;
    return ok;
}

struct MaterialFileCacheAccess {
    static MaterialFileCache::Impl* impl(MaterialFileCache* c) { return c ? c->impl_.get() : nullptr; }
};

bool load_material(const fs::path& dir, Material& out, std::string& error, MaterialFileCache* cache) {
    const fs::path mj = dir / "material.json";
    std::string text, why;
    if (!core::read_file_text(mj, text, why)) {
        error = "load_material: " + why;
        return false;
    }
    json doc;
    if (!core::parse_json_strict(text, doc, why)) {  // duplicate keys are errors, with line and column
        error = "load_material: '" + mj.string() + "' is not valid JSON: " + why;
        return false;
    }
    if (!doc.is_object() || !doc.contains("matgraph_material") || !doc["matgraph_material"].is_number_integer()) {
        error = "load_material: '" + mj.string() + "' is not a matgraph material (no 'matgraph_material' version)";
        return false;
    }
    if (doc["matgraph_material"].get<int>() > kMaterialFormatVersion) {
        error = "load_material: '" + mj.string() + "' has format version " +
                std::to_string(doc["matgraph_material"].get<int>()) + ", newer than this matgraph (" +
                std::to_string(kMaterialFormatVersion) + ")";
        return false;
    }
    Material m;
    Reader r{dir, {}, MaterialFileCacheAccess::impl(cache)};
    try {
        const json maps = doc.value("maps", json::object());
        if (!maps.is_object()) return error = "load_material: '" + mj.string() + "': 'maps' is not an object", false;
        const std::pair<const char*, std::pair<Map*, Kind>> simple[] = {
            {"height", {&m.height, Kind::data}},         {"diffuse", {&m.diffuse, Kind::colour}},
            {"specular_mask", {&m.specular_mask, Kind::data}}, {"fresnel", {&m.fresnel, Kind::data}},
            {"rotation", {&m.rotation, Kind::hue}}};
        for (const auto& [name, target] : simple)
            if (maps.contains(name) && !r.map(maps[name], name, target.second, *target.first))
                return error = "load_material: " + r.error, false;
        if (maps.contains("index") && !r.index(maps["index"], m.index)) return error = "load_material: " + r.error, false;
        if (!maps.contains("specular") || !maps["specular"].is_array())
            return error = "load_material: '" + mj.string() + "': no 'specular' map list", false;
        for (size_t k = 0; k < maps["specular"].size(); ++k) {
            Map s;
            if (!r.map(maps["specular"][k], "specular_" + std::to_string(k), Kind::colour, s))
                return error = "load_material: " + r.error, false;
            m.specular_maps.push_back(std::move(s));
        }
        if (doc.contains("tilt")) {
            const json& t = doc["tilt"];
            m.tilt.points.clear();
            for (const auto& p : t.at("points")) m.tilt.points.emplace_back(p.at(0).get<float>(), p.at(1).get<float>());
            m.tilt.linear = t.value("interpolation", std::string("monotone")) == "linear";
        }
        const json sc = doc.value("scalars", json::object());
        m.depth = sc.value("depth", m.depth);
        m.specular_scale = sc.value("specular_scale", m.specular_scale);
        if (sc.contains("tiling")) {
            m.tiling_u = sc["tiling"].at(0).get<float>();
            m.tiling_v = sc["tiling"].at(1).get<float>();
        }
        m.provenance = doc.value("provenance", json::object());
    } catch (const std::exception& e) {
        error = "load_material: '" + mj.string() + "': malformed entry: " + e.what();
        return false;
    }
    const auto problems = m.validate();
    if (!problems.empty()) {
        error = "load_material: '" + mj.string() + "': " + problems.front();
        return false;
    }
    out = std::move(m);
    return true;
}

}  // namespace matgraph::render
