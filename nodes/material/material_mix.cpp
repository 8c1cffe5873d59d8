// matgraph — nodes/material/material_mix.cpp: mix_materials.
#include "nodes/material/material_mix.h"

#include "core/curve.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "core/math.h"
#include "nodes/common.h"
#include "nodes/material/material_nodes.h"
#include "render/tilt.h"

namespace matgraph::nodes {

namespace {

using render::Map;
using render::Material;

// The weight of b: one value for the whole material, or one per texel.
struct Weights {
    bool uniform = true;
    float value = 0.f;     // when uniform
    std::vector<float> t;  // per texel otherwise
    float at(size_t i) const { return uniform ? value : t[i]; }
};

// A map's values read in place (float images) or from a copy; constants repeat for every texel.
struct View {
    const float* px = nullptr;
    std::vector<float> own;
    int c = 1;
    bool image = false;
    float operator()(size_t i, int k) const { return image ? px[i * size_t(c) + size_t(k)] : px[k]; }
};

View view(const Map& m, int c) {
    View v;
    v.c = c;
    if (m.image) {
        v.image = true;
        const OIIO::ImageBuf& img = *m.image;
        if (img.spec().format == OIIO::TypeDesc::FLOAT && img.storage() == OIIO::ImageBuf::LOCALBUFFER &&
            img.localpixels() && img.spec().nchannels == c) {
            v.px = static_cast<const float*>(img.localpixels());
        } else {
            v.own = read_pixels(img);
            v.px = v.own.data();
        }
        return v;
    }
    v.own.assign(size_t(c), m.constant.empty() ? 0.f : m.constant.back());
    for (int k = 0; k < c && k < int(m.constant.size()); ++k) v.own[size_t(k)] = m.constant[size_t(k)];
    v.px = v.own.data();
    return v;
}

// A new float image whose pixels `fill` writes in place (no zeroing, no copy: this runs per slider step).
template <class Fill>
Map new_map(int W, int H, int c, Fill&& fill) {
    auto img = std::make_shared<OIIO::ImageBuf>(OIIO::ImageSpec(W, H, c, OIIO::TypeDesc::FLOAT),
                                                OIIO::InitializePixels::No);
    fill(static_cast<float*>(img->localpixels()));
    return Map(ImagePtr(std::move(img)));
}

// (1 - t) a + t b for every channel; a constant when both maps are and the weight is uniform.
Map blend(const Map& a, const Map& b, int c, const Weights& w, int W, int H) {
    const View va = view(a, c), vb = view(b, c);
    if (!va.image && !vb.image && w.uniform) {
        std::vector<float> k(static_cast<size_t>(c), 0.f);
        for (int j = 0; j < c; ++j) k[size_t(j)] = va(0, j) * (1.f - w.value) + vb(0, j) * w.value;
        return Map(std::move(k));
    }
    const size_t n = size_t(W) * size_t(H);
    return new_map(W, H, c, [&](float* px) {
        for (size_t i = 0; i < n; ++i) {
            const float t = w.at(i);
            for (int j = 0; j < c; ++j) px[i * size_t(c) + size_t(j)] = va(i, j) * (1.f - t) + vb(i, j) * t;
        }
    });
}

// The height-aware remap: at t = 1/2 the higher surface wins over a band `c` wide; t = 0 and 1 stay exact.
void height_aware(const Material& a, const Material& b, float c, int W, int H, Weights& w) {
    const View ha = view(a.height, 1), hb = view(b.height, 1);
    const float d = std::max(a.depth, b.depth);
    const float sa = d > 0.f ? a.depth / d : 1.f, sb = d > 0.f ? b.depth / d : 1.f;
    c = std::max(c, 1e-3f);
    const size_t n = size_t(W) * size_t(H);
    std::vector<float> t(n);
    for (size_t i = 0; i < n; ++i) {
        const float diff = hb(i, 0) * sb - ha(i, 0) * sa;  // in [-1, 1]
        const float s = (diff + (2.f * w.at(i) - 1.f) * (1.f + c)) / (2.f * c) + 0.5f;
        t[i] = std::clamp(s, 0.f, 1.f);
    }
    w.uniform = false;
    w.t = std::move(t);
}

Map blend_height(const Material& a, const Material& b, const Weights& w, int W, int H, float& depth) {
    depth = w.uniform ? a.depth * (1.f - w.value) + b.depth * w.value : std::max(a.depth, b.depth);
    const float inv = depth > 0.f ? 1.f / depth : 0.f;
    // With no depth at all the heights have no scale to share: blend them as they are.
    const float da = depth > 0.f ? a.depth : 1.f, db = depth > 0.f ? b.depth : 1.f, s = depth > 0.f ? inv : 1.f;
    const View va = view(a.height, 1), vb = view(b.height, 1);
    auto one = [&](size_t i, float t) { return (va(i, 0) * da * (1.f - t) + vb(i, 0) * db * t) * s; };
    if (!va.image && !vb.image && w.uniform) return Map(std::vector<float>{std::clamp(one(0, w.value), 0.f, 1.f)});
    const size_t n = size_t(W) * size_t(H);
    return new_map(W, H, 1, [&](float* px) {
        for (size_t i = 0; i < n; ++i) px[i] = std::clamp(one(i, w.at(i)), 0.f, 1.f);
    });
}

Map blend_rotation(const Map& a, const Map& b, const Weights& w, int W, int H) {
    const View va = view(a, 1), vb = view(b, 1);
    auto one = [&](size_t i, float t) {
        const float x = std::cos(va(i, 0)) * (1.f - t) + std::cos(vb(i, 0)) * t;
        const float y = std::sin(va(i, 0)) * (1.f - t) + std::sin(vb(i, 0)) * t;
        // Opposite angles at equal weight cancel: keep the angle of the heavier side.
        float r = (x * x + y * y > 1e-12f) ? std::atan2(y, x) : (t < 0.5f ? va(i, 0) : vb(i, 0));
        r = std::fmod(r, kTwoPi);
        if (r < 0.f) r += kTwoPi;
        return r >= kTwoPi ? 0.f : r;
    };
    if (!va.image && !vb.image && w.uniform) return Map(std::vector<float>{one(0, w.value)});
    const size_t n = size_t(W) * size_t(H);
    return new_map(W, H, 1, [&](float* px) {
        for (size_t i = 0; i < n; ++i) px[i] = one(i, w.at(i));
    });
}

render::TiltCurve blend_tilt(const render::TiltCurve& a, const render::TiltCurve& b, float t) {
    if (a.points == b.points && a.linear == b.linear) return a;
    if (a.is_identity() && b.is_identity()) return render::TiltCurve{};
    render::TiltCurve out;
    out.linear = true;
    out.points.clear();
    constexpr int kPoints = 33;
    const MonotoneCurve ca(a.points, a.linear), cb(b.points, b.linear);
    for (int k = 0; k < kPoints; ++k) {
        const float x = float(k) / float(kPoints - 1);
        const float y = ca(x) * (1.f - t) + cb(x) * t;
        out.points.emplace_back(x, std::clamp(y, 0.f, 1.f));
    }
    return out;
}

bool same_size(const Map& a, const Map& b) {
    if (!a.image || !b.image) return true;
    return a.image->spec().width == b.image->spec().width && a.image->spec().height == b.image->spec().height;
}

// Each texel keeps its lobes: the maps of a, then those of b; index channels (1 - t) w_a and t w_b.
void merge_specular(const Material& a, const Material& b, const Weights& w, int W, int H, Material& out) {
    const int ka = int(a.specular_maps.size()), kb = int(b.specular_maps.size()), k = ka + kb;
    out.specular_maps = a.specular_maps;
    out.specular_maps.insert(out.specular_maps.end(), b.specular_maps.begin(), b.specular_maps.end());
    const Map one(std::vector<float>{1.f});
    const View ia = view(ka > 1 ? a.index : one, ka), ib = view(kb > 1 ? b.index : one, kb);
    const int w_ = std::max(W, 1), h_ = std::max(H, 1);
    auto fill = [&](float* px, size_t n) {
        for (size_t i = 0; i < n; ++i) {
            const float t = w.at(i);
            float* o = &px[i * size_t(k)];
            for (int j = 0; j < ka; ++j) o[j] = ia(ka > 1 ? i : 0, j) * (1.f - t);
            for (int j = 0; j < kb; ++j) o[ka + j] = ib(kb > 1 ? i : 0, j) * t;
        }
    };
    if (ia.image || ib.image || !w.uniform) {
        out.index = new_map(w_, h_, k, [&](float* px) { fill(px, size_t(w_) * size_t(h_)); });
    } else {
        std::vector<float> px(static_cast<size_t>(k), 0.f);
        fill(px.data(), 1);
        out.index = Map(std::move(px));
    }
}

bool blend_specular(const Material& a, const Material& b, const Weights& w, int W, int H, Material& out,
                    std::string& error) {
    const size_t ka = a.specular_maps.size(), kb = b.specular_maps.size();
    bool pairwise = w.uniform && ka == kb;
    for (size_t k = 0; pairwise && k < ka; ++k) {
        const Map &sa = a.specular_maps[k], &sb = b.specular_maps[k];
        pairwise = sa.is_constant() == sb.is_constant() && same_size(sa, sb);
    }
    if (!pairwise) {
        if (int(ka + kb) > render::kMaxSpecularMaps)
            return error = "specular maps: " + std::to_string(ka) + " + " + std::to_string(kb) + " is more than " +
                           std::to_string(render::kMaxSpecularMaps),
                   false;
        merge_specular(a, b, w, W, H, out);
        return true;
    }
    out.specular_maps.clear();
    for (size_t k = 0; k < ka; ++k) {
        const Map &sa = a.specular_maps[k], &sb = b.specular_maps[k];
        if (sa.image == sb.image && sa.constant == sb.constant) {
            out.specular_maps.push_back(sa);
            continue;
        }
        const int sw = sa.image ? sa.image->spec().width : 0, sh = sa.image ? sa.image->spec().height : 0;
        out.specular_maps.push_back(blend(sa, sb, 3, w, sw, sh));
    }
    out.index = ka > 1 ? blend(a.index, b.index, int(ka), w, W, H) : Map{};
    return true;
}

// Structural checks of one input material; its pixels were checked finite when it was made.
bool check_material(const Material& m, const char* name, int& W, int& H, std::string& error) {
    if (m.specular_maps.empty()) return error = std::string("material '") + name + "': no specular map", false;
    const int k = int(m.specular_maps.size());
    const std::pair<const Map*, int> maps[] = {{&m.diffuse, 3}, {&m.height, 1},   {&m.specular_mask, 1},
                                               {&m.fresnel, 1}, {&m.rotation, 1}, {&m.index, k}};
    const char* names[] = {"diffuse", "height", "specular_mask", "fresnel", "rotation", "index"};
    for (size_t j = 0; j < 6; ++j) {
        const Map& map = *maps[j].first;
        if (j == 5 && k == 1) continue;
        const std::string where = std::string("material '") + name + "' map '" + names[j] + "': ";
        if (!map.image) {
            if (map.constant.empty()) return error = where + "no image and no constant", false;
            continue;
        }
        const auto& s = map.image->spec();
        if (s.nchannels != maps[j].second)
            return error = where + std::to_string(s.nchannels) + " channel(s), expected " +
                           std::to_string(maps[j].second),
                   false;
        if (W == 0) W = s.width, H = s.height;
        if (s.width != W || s.height != H)
            return error = where + std::to_string(s.width) + "x" + std::to_string(s.height) + ", but the maps are " +
                           std::to_string(W) + "x" + std::to_string(H),
                   false;
    }
    for (const Map& s : m.specular_maps)
        if (s.image && s.image->spec().nchannels != 3)
            return error = std::string("material '") + name + "': a specular map without 3 channels", false;
    return true;
}

}  // namespace

bool mix_materials(const render::Material& a, const render::Material& b, const MixOptions& options,
                   render::Material& out, std::string& error) {
    if (!(options.weight >= 0.f && options.weight <= 1.f))
        return error = "parameter 'weight': " + std::to_string(options.weight) + " is outside [0, 1]", false;
    if (!(options.transition > 0.f && options.transition <= 1.f))
        return error = "parameter 'transition': expected (0, 1]", false;
    int W = 0, H = 0;
    if (!check_material(a, "a", W, H, error) || !check_material(b, "b", W, H, error)) return false;
    if (a.tiling_u != b.tiling_u || a.tiling_v != b.tiling_v)
        return error = "materials 'a' and 'b': different tiling (mixing needs the same texel layout)", false;

    Weights w;
    w.value = options.weight;
    if (options.mask) {
        const auto& s = options.mask->spec();
        if (s.nchannels != 1) return error = "input 'mask': expected 1 channel", false;
        if (W == 0) W = s.width, H = s.height;
        if (s.width != W || s.height != H)
            return error = "input 'mask': " + std::to_string(s.width) + "x" + std::to_string(s.height) +
                           " but the materials are " + std::to_string(W) + "x" + std::to_string(H),
                   false;
        if (!all_finite(*options.mask)) return error = "input 'mask': NaN/Inf pixels", false;
        const View m = view(Map(options.mask), 1);
        w.uniform = false;
        w.t.resize(size_t(W) * size_t(H));
        for (size_t i = 0; i < w.t.size(); ++i) w.t[i] = std::clamp(m(i, 0) * options.weight, 0.f, 1.f);
    }
    if (options.height_aware) {
        if (W == 0) W = H = 1;  // two constant heights: one texel decides
        height_aware(a, b, options.transition, W, H, w);
    }
    if (w.uniform && (w.value == 0.f || w.value == 1.f)) {
        out = w.value == 0.f ? a : b;
        return true;
    }
    if (!w.uniform) {
        const bool all0 = std::all_of(w.t.begin(), w.t.end(), [](float t) { return t == 0.f; });
        const bool all1 = !all0 && std::all_of(w.t.begin(), w.t.end(), [](float t) { return t == 1.f; });
        if (all0 || all1) {
            out = all0 ? a : b;
            return true;
        }
        if (W * H == 1) w.uniform = true, w.value = w.t[0];  // constant maps: keep them constants
    }

    render::Material m;
    m.diffuse = blend(a.diffuse, b.diffuse, 3, w, W, H);
    m.fresnel = blend(a.fresnel, b.fresnel, 1, w, W, H);
    if (a.specular_scale == b.specular_scale) {
        m.specular_scale = a.specular_scale;
        m.specular_mask = blend(a.specular_mask, b.specular_mask, 1, w, W, H);
    } else {
        // Fold each scale into its mask so that the product mask * scale is what is blended.
        m.specular_scale = w.uniform ? a.specular_scale * (1.f - w.value) + b.specular_scale * w.value
                                     : std::max(a.specular_scale, b.specular_scale);
        const float s = m.specular_scale > 0.f ? 1.f / m.specular_scale : 0.f;
        Map ma = a.specular_mask, mb = b.specular_mask;
        auto scaled = [&](const Map& src, float f) {
            const View v = view(src, 1);
            if (!v.image) return Map(std::vector<float>{v(0, 0) * f});
            return new_map(W, H, 1, [&](float* px) {
                for (size_t i = 0; i < size_t(W) * size_t(H); ++i) px[i] = v(i, 0) * f;
            });
        };
        m.specular_mask = blend(scaled(ma, a.specular_scale * s), scaled(mb, b.specular_scale * s), 1, w, W, H);
    }
    m.height = blend_height(a, b, w, W, H, m.depth);
    m.rotation = blend_rotation(a.rotation, b.rotation, w, W, H);
    if (!blend_specular(a, b, w, W, H, m, error)) return false;
    float mean = w.value;
    if (!w.uniform) {
        double sum = 0;
        for (float t : w.t) sum += t;
        mean = float(sum / double(w.t.size()));
    }
    m.tilt = blend_tilt(a.tilt, b.tilt, mean);
    m.tiling_u = a.tiling_u;
    m.tiling_v = a.tiling_v;
    m.provenance = nlohmann::json{{"mix", {{"a", a.provenance}, {"b", b.provenance}, {"weight", options.weight},
                                           {"mask", options.mask != nullptr}, {"height_aware", options.height_aware}}}};
    out = std::move(m);
    return true;
}

}  // namespace matgraph::nodes
