#include "nodes/specular/rotation_ops.h"

#include <atomic>
#include <cmath>

#include <OpenImageIO/imagebufalgo.h>
#include <tbb/parallel_for.h>

#include "core/math.h"
#include "nodes/common.h"
#include "render/rotation.h"

namespace matgraph::nodes {

namespace {

inline float wrap_angle(float a) {
    a = std::fmod(a, kTwoPi);
    if (a < 0.f) a += kTwoPi;
    return a >= kTwoPi ? 0.f : a;
}

// Angle of a hue pixel; images with fewer than 3 channels are achromatic, i.e. no rotation.
inline float pixel_angle(const float* p, int nc) {
    return nc >= 3 ? render::rgb_to_rotation(p[0], p[1], p[2]) : 0.f;
}

template <class F>
OIIO::ImageBuf map_pixels(const OIIO::ImageBuf& src, int out_channels, F&& f) {
    const auto& spec = src.spec();
    const int w = spec.width, h = spec.height, nc = spec.nchannels;
    const std::vector<float> px = read_pixels(src);
    std::vector<float> out(size_t(w) * h * out_channels);
    tbb::parallel_for(0, h, [&](int y) {
        for (int x = 0; x < w; ++x) {
            const size_t i = size_t(y) * w + x;
            f(&px[i * nc], nc, &out[i * out_channels]);
        }
    });
    return image_from_pixels(w, h, out_channels, out);
}
}  // namespace

OIIO::ImageBuf rotation_hue_to_cossin(const OIIO::ImageBuf& hue_rgb) {
    return map_pixels(hue_rgb, 2, [](const float* p, int nc, float* o) {
        const float a = pixel_angle(p, nc);
        o[0] = std::cos(a);
        o[1] = std::sin(a);
    });
}

OIIO::ImageBuf rotation_cossin_to_hue(const OIIO::ImageBuf& cossin) {
    return map_pixels(cossin, 3, [](const float* p, int nc, float* o) {
        const float c = p[0], s = nc >= 2 ? p[1] : 0.f;
        // A vector this short carries no direction (e.g. opposite angles averaged away): no rotation.
        const float a = (c * c + s * s > 1e-12f) ? std::atan2(s, c) : 0.f;
        const auto rgb = render::rotation_to_rgb(wrap_angle(a));
        o[0] = rgb[0], o[1] = rgb[1], o[2] = rgb[2];
    });
}

OIIO::ImageBuf rotation_hue_to_angle(const OIIO::ImageBuf& hue_rgb) {
    return map_pixels(hue_rgb, 1, [](const float* p, int nc, float* o) { o[0] = pixel_angle(p, nc); });
}

OIIO::ImageBuf rotation_angle_to_hue(const OIIO::ImageBuf& angle) {
    return map_pixels(angle, 3, [](const float* p, int, float* o) {
        const auto rgb = render::rotation_to_rgb(std::isfinite(p[0]) ? wrap_angle(p[0]) : 0.f);
        o[0] = rgb[0], o[1] = rgb[1], o[2] = rgb[2];
    });
}

bool rotation_resize(const OIIO::ImageBuf& hue_rgb, int w, int h, OIIO::ImageBuf& out, std::string& error) {
    if (hue_rgb.spec().width <= 0 || hue_rgb.spec().height <= 0)
        return error = "rotation_resize: empty image", false;
    if (w <= 0 || h <= 0) return error = "rotation_resize: target size must be positive", false;
    const OIIO::ImageBuf cs = rotation_hue_to_cossin(hue_rgb);
    OIIO::ImageBuf resized = OIIO::ImageBufAlgo::resize(cs, "", 0.f, OIIO::ROI(0, w, 0, h, 0, 1, 0, 2));
    if (resized.has_error()) return error = "rotation_resize: " + resized.geterror(), false;
    out = rotation_cossin_to_hue(resized);
    return true;
}

bool rotation_angle_field(const RotationFieldOptions& o, const OIIO::ImageBuf* direction,
                          OIIO::ImageBuf& angle, std::string& error) {
    if (!std::isfinite(o.angle_deg) || !std::isfinite(o.offset_deg) || !std::isfinite(o.centre_u) ||
        !std::isfinite(o.centre_v))
        return error = "hsv_rotation_encode: angle, offset and centre must be finite", false;
    const float deg = kDegToRad;
    const float offset = o.offset_deg * deg;
    const float sign = o.invert ? -1.f : 1.f;
    auto finish = [&](float a) { return wrap_angle(sign * (a + offset)); };

    if (o.field == RotationField::direction) {
        if (!direction || direction->spec().width <= 0 || direction->spec().height <= 0)
            return error = "hsv_rotation_encode: field 'direction_image' needs the 'direction' input", false;
        const int nc = direction->spec().nchannels;
        if (nc < 2) return error = "hsv_rotation_encode: input 'direction' needs 2 or 3 channels", false;
        std::atomic<bool> bad{false};
        const OIIO::ImageBuf img = map_pixels(*direction, 1, [&](const float* p, int, float* out) {
            float x = p[0], y = p[1];
            if (!std::isfinite(x) || !std::isfinite(y)) {
                bad.store(true, std::memory_order_relaxed);
                out[0] = 0.f;
                return;
            }
            if (o.direction_encoded) x = 2.f * x - 1.f, y = 2.f * y - 1.f;
            if (o.direction_directx) y = -y;
            out[0] = finish(x * x + y * y > 1e-12f ? std::atan2(y, x) : 0.f);
        });
        if (bad) return error = "hsv_rotation_encode: input 'direction' has a NaN/Inf pixel", false;
        angle = img;
        return true;
    }

    if (o.width <= 0 || o.height <= 0 || o.width > 16384 || o.height > 16384)
        return error = "hsv_rotation_encode: width and height must be in 1..16384", false;
    const int w = o.width, h = o.height;
    std::vector<float> out(size_t(w) * h);
    const float constant = o.angle_deg * deg;
    tbb::parallel_for(0, h, [&](int j) {
        const float v = 1.f - (j + 0.5f) / h;
        for (int i = 0; i < w; ++i) {
            const float u = (i + 0.5f) / w;
            float a = constant;
            if (o.field != RotationField::constant) {
                const float du = u - o.centre_u, dv = v - o.centre_v;
                a = (du * du + dv * dv > 0.f) ? std::atan2(dv, du) : 0.f;
                if (o.field == RotationField::circular) a += kHalfPi;
            }
            out[size_t(j) * w + i] = finish(a);
        }
    });
    angle = image_from_pixels(w, h, 1, out);
    return true;
}

}  // namespace matgraph::nodes
