// matgraph — render/trace/merge.cpp
#include "render/trace/merge.h"

#include <algorithm>
#include <cstdio>
#include <numeric>

#include <OpenImageIO/imageio.h>

#include "render/image_file.h"
#include "render/trace/film.h"

namespace matgraph::render::trace {

namespace fs = std::filesystem;

namespace {

// Appended piece by piece: GCC 12 warns falsely (-Wrestrict) on "literal" + std::string temporaries here.
std::string quoted(const fs::path& p) {
    std::string s(1, '\'');
    s += p.string();
    s += '\'';
    return s;
}
std::string at(int x, int y) {
    std::string s(1, '(');
    s += std::to_string(x);
    s += ", ";
    s += std::to_string(y);
    s += ')';
    return s;
}

int channel_index(const OIIO::ImageSpec& spec, const std::string& name) {
    for (int c = 0; c < spec.nchannels; ++c)
        if (spec.channelnames[size_t(c)] == name) return c;
    return -1;
}

// A 64-bit count stored as a decimal string (0 when absent or not a number).
uint64_t count_attribute(const OIIO::ImageSpec& spec, const char* name) {
    const std::string text = spec.get_string_attribute(name);
    try {
        return text.empty() ? 0 : std::stoull(text);
    } catch (...) {
        return 0;
    }
}

// The header fields of a part; false with a message when one is missing.
bool read_header(const fs::path& file, const OIIO::ImageSpec& spec, RenderResult& r, std::string& error) {
    if (spec.get_int_attribute("matgraph:part", 0) != 1) {
        error = quoted(file) + " is not a render part (no sample sums: render it with --tile or --samples)";
        return false;
    }
    if (spec.get_int_attribute("matgraph:stopped_early", 0) != 0) {
        error = quoted(file) + " stopped early (interrupted or out of time): render it again";
        return false;
    }
    r.width = spec.width;
    r.height = spec.height;
    r.x = spec.x;
    r.y = spec.y;
    r.full_width = spec.full_width;
    r.full_height = spec.full_height;
    r.sample_first = spec.get_int_attribute("matgraph:sample_first", -1);
    r.sample_count = spec.get_int_attribute("matgraph:sample_count", -1);
    r.spp_total = spec.get_int_attribute("matgraph:spp_total", -1);
    r.adaptive = spec.get_int_attribute("matgraph:adaptive", 0) != 0;
    r.render_key = std::string(spec.get_string_attribute("matgraph:render_key"));
    r.seed = uint32_t(spec.get_int_attribute("matgraph:seed", 0));
    r.strategy = std::string(spec.get_string_attribute("matgraph:strategy"));
    r.seconds = spec.get_float_attribute("matgraph:seconds", 0.f);
    r.build_seconds = spec.get_float_attribute("matgraph:build_seconds", 0.f);
    r.samples = count_attribute(spec, "matgraph:samples");
    r.rays = count_attribute(spec, "matgraph:rays");
    r.rejected = count_attribute(spec, "matgraph:rejected_samples");
    if (r.sample_first < 0 || r.sample_count <= 0 || r.spp_total <= 0 ||
        r.sample_first + r.sample_count > r.spp_total) {
        error = quoted(file) +
                ": its sample range metadata (matgraph:sample_first, sample_count, spp_total) is missing or "
                "invalid";
        return false;
    }
    if (r.x < 0 || r.y < 0 || r.x + r.width > r.full_width || r.y + r.height > r.full_height) {
        error = quoted(file) + ": its data window is not inside its display window";
        return false;
    }
    return true;
}

// Every part agrees with the first on what was rendered.
bool same_render(const RenderPart& a, const RenderPart& b, std::string& error) {
    const RenderResult &r = a.result, &s = b.result;
    std::string what;
    if (s.full_width != r.full_width || s.full_height != r.full_height)
        what = "full size " + std::to_string(s.full_width) + "x" + std::to_string(s.full_height) + " vs " +
               std::to_string(r.full_width) + "x" + std::to_string(r.full_height);
    else if (s.spp_total != r.spp_total)
        what = "spp " + std::to_string(s.spp_total) + " vs " + std::to_string(r.spp_total);
    else if (s.render_key != r.render_key)
        what = "render key (scene or settings) '" + s.render_key + "' vs '" + r.render_key + "'";
    else if (s.seed != r.seed)
        what = "seed " + std::to_string(s.seed) + " vs " + std::to_string(r.seed);
    else if (s.adaptive != r.adaptive)
        what = std::string("adaptive sampling ") + (s.adaptive ? "on" : "off") + " vs " +
               (r.adaptive ? "on" : "off");
    else if (s.strategy != r.strategy)
        what = "strategy " + s.strategy + " vs " + r.strategy;
    if (what.empty()) return true;
    error = quoted(b.file) + " is not a part of the same render as " + quoted(a.file) + ": " + what;
    return false;
}

// 64-bit FNV-1a over the bytes that decide a render's pixels.
uint64_t fnv1a(const std::string& bytes, uint64_t h = 1469598103934665603ull) {
    for (unsigned char c : bytes) h = (h ^ c) * 1099511628211ull;
    return h;
}

}  // namespace

std::string render_key(const std::string& scene_bytes, const std::string& material_id,
                       const RenderOptions& o) {
    char settings[320];
    std::snprintf(settings, sizeof settings,
                  "|%dx%d|spp%d|d%d|seed%u|s%d|m%d|dl%d|te%.9g|min%d|lc%.9g|mat:", o.width, o.height, o.spp,
                  o.max_depth, o.seed, int(o.strategy), int(o.meso), o.displacement_level,
                  double(o.target_error), o.target_error > 0.f ? o.min_spp : 0, double(o.bsdf_light_choice));
    char hex[17];
    std::snprintf(hex, sizeof hex, "%016llx",
                  (unsigned long long)fnv1a(settings + material_id, fnv1a(scene_bytes)));
    return hex;
}

bool read_render_part(const fs::path& file, RenderPart& part, std::string& error) {
    part = RenderPart();
    part.file = file;
    if (!check_image_file(file, error)) return false;
    auto in = OIIO::ImageInput::open(file.string());
    if (!in) return (error = "cannot read " + quoted(file) + ": " + OIIO::geterror()), false;
    const OIIO::ImageSpec spec = in->spec();
    RenderResult& r = part.result;
    if (!read_header(file, spec, r, error)) return false;
    const int spp_ch = channel_index(spec, "spp");
    std::vector<int> sum_ch(size_t(kSumQuantities * kFixedPieces), -1);
    for (int q = 0; q < kSumQuantities; ++q)
        for (int i = 0; i < kFixedPieces; ++i) {
            const std::string name = sum_channel_name(q, i);
            if ((sum_ch[size_t(q * kFixedPieces + i)] = channel_index(spec, name)) < 0)
                return (error = quoted(file) + " has no channel '" + name + "'"), false;
        }
    if (spp_ch < 0) return (error = quoted(file) + " has no channel 'spp'"), false;
    const size_t n = size_t(spec.width) * spec.height, nc = size_t(spec.nchannels);
    std::vector<float> px(n * nc);
    if (!in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, px.data()))
        return (error = "cannot read " + quoted(file) + ": " + in->geterror()), false;
    r.sums.reset(spec.width, spec.height);
    float pieces[kFixedPieces];
    for (size_t k = 0; k < n; ++k) {
        const float* p = &px[k * nc];
        for (int q = 0; q < kSumQuantities; ++q) {
            for (int i = 0; i < kFixedPieces; ++i) pieces[i] = p[sum_ch[size_t(q * kFixedPieces + i)]];
            if (!fixed_from_pieces(pieces, r.sums.pixel(k)[q]))
                return (error = quoted(file) + ": corrupt sum channels at pixel " +
                                at(r.x + int(k % size_t(spec.width)), r.y + int(k / size_t(spec.width)))),
                       false;
        }
        r.sums.count[k] = int(p[spp_ch]);
        // Adaptive sampling stops pixels early (only whole sample ranges are rendered adaptively).
        const bool ok = r.adaptive ? r.sums.count[k] >= 1 && r.sums.count[k] <= r.sample_count
                                   : r.sums.count[k] == r.sample_count;
        if (!ok)
            return (error = quoted(file) + ": pixel " +
                            at(r.x + int(k % size_t(spec.width)), r.y + int(k / size_t(spec.width))) +
                            " holds " + std::to_string(r.sums.count[k]) + " samples, its header says " +
                            std::to_string(r.sample_count)),
                   false;
    }
    return true;
}

bool merge_render_parts(const std::vector<RenderPart>& parts, RenderResult& out, std::string& error) {
    if (parts.empty()) return (error = "no parts to merge"), false;
    for (const RenderPart& p : parts)
        if (!same_render(parts[0], p, error)) return false;
    const RenderResult& ref = parts[0].result;
    const int W = ref.full_width, H = ref.full_height, S = ref.spp_total;
    // Parts in order of their first sample: then a pixel's next expected sample index tells overlap
    // (a part starts before it) from a gap (a part starts after it) in one pass.
    std::vector<size_t> order(parts.size());
    std::iota(order.begin(), order.end(), size_t(0));
    std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
        return parts[a].result.sample_first < parts[b].result.sample_first;
    });
    FilmSums film;
    film.reset(W, H);
    std::vector<int> next(size_t(W) * H, 0);
    out = RenderResult();
    for (size_t o : order) {
        const RenderPart& part = parts[o];
        const RenderResult& r = part.result;
        const int first = r.sample_first, end = first + r.sample_count;
        for (int y = r.y; y < r.y + r.height; ++y)
            for (int x = r.x; x < r.x + r.width; ++x) {
                const size_t k = size_t(y) * W + x, j = size_t(y - r.y) * r.width + (x - r.x);
                if (next[k] > first)
                    return (error = quoted(part.file) + " overlaps another part: pixel " + at(x, y) +
                                    " sample " + std::to_string(first) + " is in both"),
                           false;
                if (next[k] < first)
                    return (error = "pixel " + at(x, y) + " has no part with samples " +
                                    std::to_string(next[k]) + ".." + std::to_string(first - 1) +
                                    " (a part is missing before " + quoted(part.file) + ")"),
                           false;
                next[k] = end;
                FixedSum* dst = film.pixel(k);
                const FixedSum* src = r.sums.pixel(j);
                for (int q = 0; q < kSumQuantities; ++q) dst[q] += src[q];
                film.count[k] += r.sums.count[j];
            }
        out.seconds += r.seconds;
        out.build_seconds += r.build_seconds;
        out.samples += r.samples;
        out.rays += r.rays;
        out.rejected += r.rejected;
    }
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x)
            if (next[size_t(y) * W + x] != S)
                return (error = "pixel " + at(x, y) + " has samples 0.." +
                                std::to_string(next[size_t(y) * W + x] - 1) + " of 0.." +
                                std::to_string(S - 1) + ": a part is missing (" +
                                std::to_string(parts.size()) + " parts given)"),
                       false;
    resolve_film(film, out);
    out.full_width = W;
    out.full_height = H;
    out.sample_count = S;
    out.spp_total = S;
    out.seed = ref.seed;
    out.strategy = ref.strategy;
    out.render_key = ref.render_key;
    out.adaptive = ref.adaptive;
    return true;
}

}  // namespace matgraph::render::trace
