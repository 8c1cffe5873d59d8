// matgraph — render/preview/patterns.cpp
#include "render/preview/patterns.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <vector>

#include <OpenImageIO/imagebufalgo.h>

#include "core/math.h"
#include "core/random.h"
#include "render/rotation.h"

namespace matgraph::render {

namespace {

// 5x7 block letters for the fallback (rows top to bottom, bit 4 = leftmost column). Letters not listed
// are drawn as a filled box so the text's extent stays visible.
struct Glyph {
    char c;
    uint8_t rows[7];
};
constexpr Glyph kGlyphs[] = {
    {'A', {14, 17, 17, 31, 17, 17, 17}}, {'B', {30, 17, 17, 30, 17, 17, 30}}, {'C', {14, 17, 16, 16, 16, 17, 14}},
    {'D', {30, 17, 17, 17, 17, 17, 30}}, {'E', {31, 16, 16, 30, 16, 16, 31}}, {'F', {31, 16, 16, 30, 16, 16, 16}},
    {'G', {14, 17, 16, 23, 17, 17, 15}}, {'H', {17, 17, 17, 31, 17, 17, 17}}, {'I', {14, 4, 4, 4, 4, 4, 14}},
    {'J', {7, 2, 2, 2, 2, 18, 12}},      {'K', {17, 18, 20, 24, 20, 18, 17}}, {'L', {16, 16, 16, 16, 16, 16, 31}},
    {'M', {17, 27, 21, 21, 17, 17, 17}}, {'N', {17, 17, 25, 21, 19, 17, 17}}, {'O', {14, 17, 17, 17, 17, 17, 14}},
    {'P', {30, 17, 17, 30, 16, 16, 16}}, {'Q', {14, 17, 17, 17, 21, 18, 13}}, {'R', {30, 17, 17, 30, 20, 18, 17}},
    {'S', {15, 16, 16, 14, 1, 1, 30}},   {'T', {31, 4, 4, 4, 4, 4, 4}},       {'U', {17, 17, 17, 17, 17, 17, 14}},
    {'V', {17, 17, 17, 17, 17, 10, 4}},  {'W', {17, 17, 17, 21, 21, 21, 10}}, {'X', {17, 17, 10, 4, 10, 17, 17}},
    {'Y', {17, 17, 10, 4, 4, 4, 4}},     {'Z', {31, 1, 2, 4, 8, 16, 31}},     {' ', {0, 0, 0, 0, 0, 0, 0}},
};

const uint8_t* glyph(char c) {
    static const uint8_t box[7] = {31, 31, 31, 31, 31, 31, 31};
    const char u = char(std::toupper(static_cast<unsigned char>(c)));
    for (const auto& g : kGlyphs)
        if (g.c == u) return g.rows;
    return box;
}

void block_letters(const TextMaskOptions& o, std::vector<float>& px) {
    const int cell = std::max(1, o.font_size / 7);  // pixels per font dot
    const int n = int(o.text.size());
    const int tw = n * 6 * cell - cell, th = 7 * cell;
    const int x0 = int(std::lround(o.centre_x * o.width)) - tw / 2, y0 = int(std::lround(o.centre_y * o.height)) - th / 2;
    for (int k = 0; k < n; ++k) {
        const uint8_t* g = glyph(o.text[size_t(k)]);
        for (int r = 0; r < 7; ++r)
            for (int c = 0; c < 5; ++c) {
                if (!(g[r] >> (4 - c) & 1)) continue;
                for (int y = y0 + r * cell; y < y0 + (r + 1) * cell; ++y)
                    for (int x = x0 + (k * 6 + c) * cell; x < x0 + (k * 6 + c + 1) * cell; ++x)
                        if (x >= 0 && y >= 0 && x < o.width && y < o.height) px[size_t(y) * o.width + x] = 1.f;
            }
    }
}


}  // namespace

bool text_mask(const TextMaskOptions& o, OIIO::ImageBuf& out, std::string& how, std::string& error) {
    if (o.width < 1 || o.height < 1 || o.width > 16384 || o.height > 16384)
        return (error = "text mask: size must be in [1, 16384]"), false;
    if (o.font_size < 1 || o.font_size > 4096) return (error = "text mask: font_size must be in [1, 4096]"), false;
    out.reset(OIIO::ImageSpec(o.width, o.height, 1, OIIO::TypeDesc::FLOAT));
    OIIO::ImageBufAlgo::zero(out);
    bool drawn = false;
    if (!o.force_block_letters && !o.text.empty()) {
        const float white = 1.f;
        drawn = OIIO::ImageBufAlgo::render_text(out, int(std::lround(o.centre_x * o.width)),
                                                int(std::lround(o.centre_y * o.height)), o.text, o.font_size, o.font,
                                                OIIO::cspan<float>(&white, 1), OIIO::ImageBufAlgo::TextAlignX::Center,
                                                OIIO::ImageBufAlgo::TextAlignY::Center);
        (void)out.geterror();
    }
    if (drawn) {
        how = "font " + o.font;
        return true;
    }
    std::vector<float> px(size_t(o.width) * o.height, 0.f);
    block_letters(o, px);
    out.set_pixels(out.roi(), OIIO::TypeDesc::FLOAT, px.data());
    how = "block letters";
    return true;
}

bool spray_dots(const SprayOptions& o, OIIO::ImageBuf& mask, OIIO::ImageBuf& rotation, std::string& error) {
    if (o.width < 1 || o.height < 1 || o.width > 16384 || o.height > 16384)
        return (error = "spray dots: size must be in [1, 16384]"), false;
    if (o.count < 0 || o.count > 10000000) return (error = "spray dots: count must be in [0, 10000000]"), false;
    if (!(o.radius_min > 0.f) || !(o.radius_max >= o.radius_min) || o.radius_max > 1000.f)
        return (error = "spray dots: need 0 < radius_min <= radius_max <= 1000"), false;
    const int w = o.width, h = o.height;
    std::vector<float> m(size_t(w) * h, 0.f), rgb(size_t(w) * h * 3, 0.f);
    SplitMix64 rng{uint64_t(o.seed) * 0x2545F4914F6CDD1Dull + 1};
    for (int d = 0; d < o.count; ++d) {
        const float cx = rng.uniform_float() * w, cy = rng.uniform_float() * h;
        const float r = o.radius_min + (o.radius_max - o.radius_min) * rng.uniform_float();
        const auto hue = rotation_to_rgb(rng.uniform_float() * kTwoPi);
        const int ri = int(std::ceil(r + 1.f));
        for (int y = int(cy) - ri; y <= int(cy) + ri; ++y)
            for (int x = int(cx) - ri; x <= int(cx) + ri; ++x) {
                int xx = x, yy = y;
                if (o.wrap) {
                    xx = ((x % w) + w) % w;
                    yy = ((y % h) + h) % h;
                } else if (x < 0 || y < 0 || x >= w || y >= h) {
                    continue;
                }
                // One pixel of soft edge, like an airbrush speck.
                const float dist = std::hypot(float(x) + 0.5f - cx, float(y) + 0.5f - cy);
                const float a = std::clamp(r - dist + 0.5f, 0.f, 1.f);
                const size_t i = size_t(yy) * w + xx;
                if (a > m[i]) {
                    m[i] = a;
                    for (int c = 0; c < 3; ++c) rgb[i * 3 + c] = hue[size_t(c)];
                }
            }
    }
    mask.reset(OIIO::ImageSpec(w, h, 1, OIIO::TypeDesc::FLOAT));
    mask.set_pixels(mask.roi(), OIIO::TypeDesc::FLOAT, m.data());
    rotation.reset(OIIO::ImageSpec(w, h, 3, OIIO::TypeDesc::FLOAT));
    rotation.set_pixels(rotation.roi(), OIIO::TypeDesc::FLOAT, rgb.data());
    return true;
}

bool cell_pattern(const CellOptions& o, OIIO::ImageBuf& height, OIIO::ImageBuf& color, std::string& error) {
    if (o.width < 1 || o.height < 1 || o.width > 16384 || o.height > 16384)
        return (error = "cell pattern: size must be in [1, 16384]"), false;
    if (o.cells < 1 || o.cells > 1024) return (error = "cell pattern: cells must be in [1, 1024]"), false;
    const int g = o.cells, w = o.width, h = o.height;
    SplitMix64 rng{uint64_t(o.seed) * 0x9E3779B97F4A7C15ull + 7};
    std::vector<float> fx(size_t(g) * g), fy(size_t(g) * g), noise(size_t(g * 4) * (g * 4));
    for (size_t i = 0; i < fx.size(); ++i) fx[i] = rng.uniform_float(), fy[i] = rng.uniform_float();
    for (float& v : noise) v = rng.uniform_float();
    std::vector<float> hv(size_t(w) * h), cv(size_t(w) * h * 3);
    const int ng = g * 4;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const float u = (x + 0.5f) / w * g, v = (y + 0.5f) / h * g;
            const int cx = int(u), cy = int(v);
            float d1 = 1e9f, d2 = 1e9f;
            for (int dy = -1; dy <= 1; ++dy)
                for (int dx = -1; dx <= 1; ++dx) {
                    const int gx = ((cx + dx) % g + g) % g, gy = ((cy + dy) % g + g) % g;
                    const float px = float(cx + dx) + fx[size_t(gy) * g + gx], py = float(cy + dy) + fy[size_t(gy) * g + gx];
                    const float d = std::hypot(u - px, v - py);
                    if (d < d1) d2 = d1, d1 = d;
                    else if (d < d2) d2 = d;
                }
            // Distance to the cell border (F2 - F1), shaped into ridges or pebbles.
            const float edge = std::clamp((d2 - d1) * 2.f, 0.f, 1.f);
            const float shaped = std::pow(edge, 1.f - 0.8f * std::clamp(o.roundness, 0.f, 1.f));
            // Bilinear value noise on a 4x finer grid for grain.
            const float nu = (x + 0.5f) / w * ng, nv = (y + 0.5f) / h * ng;
            const int ix = int(nu), iy = int(nv);
            const float ax = nu - ix, ay = nv - iy;
            auto N = [&](int a, int b) { return noise[size_t((b % ng + ng) % ng) * ng + size_t((a % ng + ng) % ng)]; };
            const float n = (N(ix, iy) * (1 - ax) + N(ix + 1, iy) * ax) * (1 - ay) +
                            (N(ix, iy + 1) * (1 - ax) + N(ix + 1, iy + 1) * ax) * ay;
            const float hh = std::clamp((1.f - o.grain) * shaped + o.grain * n, 0.f, 1.f);
            const size_t i = size_t(y) * w + x;
            hv[i] = hh;
            const float shade = 1.f - o.color_variation * (1.f - hh);
            for (int c = 0; c < 3; ++c) cv[i * 3 + c] = std::max(0.f, o.color[c] * shade);
        }
    height.reset(OIIO::ImageSpec(w, h, 1, OIIO::TypeDesc::FLOAT));
    height.set_pixels(height.roi(), OIIO::TypeDesc::FLOAT, hv.data());
    color.reset(OIIO::ImageSpec(w, h, 3, OIIO::TypeDesc::FLOAT));
    color.set_pixels(color.roi(), OIIO::TypeDesc::FLOAT, cv.data());
    return true;
}

}  // namespace matgraph::render
