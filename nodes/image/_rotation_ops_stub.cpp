// TEMPORARY stand-in for nodes/specular/rotation_ops.cpp (owned by the h-specular branch), so that the
// h-image branch links before that branch is merged. Delete this file once the real implementation is in.
#include <algorithm>
#include <cmath>
#include <vector>

#include "nodes/specular/rotation_ops.h"

namespace matgraph::nodes {
namespace {
constexpr float kTwoPi = 6.28318530717958647692f;

float hue_angle(float r, float g, float b) {
    const float mx = std::max(r, std::max(g, b)), mn = std::min(r, std::min(g, b));
    const float d = mx - mn;
    if (mx <= 0.f || d / mx < 0.05f) return 0.f;
    float h;
    if (mx == r) h = (g - b) / d;
    else if (mx == g) h = 2.f + (b - r) / d;
    else h = 4.f + (r - g) / d;
    h /= 6.f;
    if (h < 0.f) h += 1.f;
    return h * kTwoPi;
}

void angle_rgb(float a, float* rgb) {
    float h = a / kTwoPi;
    h = (h - std::floor(h)) * 6.f;
    const int i = std::min(5, int(h));
    const float f = h - i;
    const float q = 1.f - f, t = f;
    const float table[6][3] = {{1, t, 0}, {q, 1, 0}, {0, 1, t}, {0, q, 1}, {t, 0, 1}, {1, 0, q}};
    for (int c = 0; c < 3; ++c) rgb[c] = table[i][c];
}

OIIO::ImageBuf make(int w, int h, int c, const std::vector<float>& px) {
    OIIO::ImageBuf out(OIIO::ImageSpec(w, h, c, OIIO::TypeDesc::FLOAT));
    out.set_pixels(out.roi(), OIIO::TypeDesc::FLOAT, px.data());
    return out;
}

std::vector<float> pixels(const OIIO::ImageBuf& img) {
    const auto& s = img.spec();
    std::vector<float> px(size_t(s.width) * s.height * s.nchannels);
    img.get_pixels(img.roi(), OIIO::TypeDesc::FLOAT, px.data());
    return px;
}
}  // namespace

OIIO::ImageBuf rotation_hue_to_angle(const OIIO::ImageBuf& hue_rgb) {
    const auto& s = hue_rgb.spec();
    auto px = pixels(hue_rgb);
    std::vector<float> out(size_t(s.width) * s.height);
    for (size_t i = 0; i < out.size(); ++i) {
        const float* p = px.data() + i * s.nchannels;
        out[i] = s.nchannels >= 3 ? hue_angle(p[0], p[1], p[2]) : 0.f;
    }
    return make(s.width, s.height, 1, out);
}

OIIO::ImageBuf rotation_angle_to_hue(const OIIO::ImageBuf& angle) {
    const auto& s = angle.spec();
    auto px = pixels(angle);
    std::vector<float> out(size_t(s.width) * s.height * 3);
    for (size_t i = 0; i < size_t(s.width) * s.height; ++i) angle_rgb(px[i * s.nchannels], &out[i * 3]);
    return make(s.width, s.height, 3, out);
}

OIIO::ImageBuf rotation_hue_to_cossin(const OIIO::ImageBuf& hue_rgb) {
    const auto& s = hue_rgb.spec();
    auto a = pixels(rotation_hue_to_angle(hue_rgb));
    std::vector<float> out(a.size() * 2);
    for (size_t i = 0; i < a.size(); ++i) out[2 * i] = std::cos(a[i]), out[2 * i + 1] = std::sin(a[i]);
    return make(s.width, s.height, 2, out);
}

OIIO::ImageBuf rotation_cossin_to_hue(const OIIO::ImageBuf& cossin) {
    const auto& s = cossin.spec();
    auto px = pixels(cossin);
    std::vector<float> out(size_t(s.width) * s.height * 3);
    for (size_t i = 0; i < size_t(s.width) * s.height; ++i) {
        const float c = px[i * s.nchannels], sn = s.nchannels > 1 ? px[i * s.nchannels + 1] : 0.f;
        float a = (c * c + sn * sn) < 1e-12f ? 0.f : std::atan2(sn, c);
        if (a < 0.f) a += kTwoPi;
        angle_rgb(a, &out[i * 3]);
    }
    return make(s.width, s.height, 3, out);
}

}  // namespace matgraph::nodes
