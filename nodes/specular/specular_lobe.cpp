#include "nodes/specular/specular_lobe.h"

#include <algorithm>
#include <cmath>

#include <OpenImageIO/imagebufalgo.h>
#include <tbb/parallel_for.h>

#include "core/math.h"
#include "nodes/common.h"
#include "render/rotation.h"

namespace matgraph::nodes {

namespace {
constexpr float kLn2 = 0.69314718056f;

inline float wrap360(float a) {
    a = std::fmod(a, 360.f);
    return a < 0.f ? a + 360.f : a;
}

inline float smoothstep01(float x) {
    x = std::clamp(x, 0.f, 1.f);
    return x * x * (3.f - 2.f * x);
}

bool finite_all(std::initializer_list<float> v) {
    return std::all_of(v.begin(), v.end(), [](float x) { return std::isfinite(x); });
}
}  // namespace

bool specular_lobe(const LobeOptions& o, const OIIO::ImageBuf* paint, PaintMode mode, OIIO::ImageBuf& out,
                   std::string& error) {
    if (o.size < 2 || o.size > 4096)
        return error = "specular_lobe: parameter 'size' must be in 2..4096", false;
    if (!finite_all({o.color[0], o.color[1], o.color[2], o.intensity, o.width_deg, o.width_x_deg,
                     o.width_y_deg, o.angle_deg, o.theta_deg, o.belt_start_deg, o.belt_end_deg,
                     o.belt_soft_deg, o.hue_offset_deg}))
        return error = "specular_lobe: every parameter must be finite", false;
    if (o.intensity < 0.f) return error = "specular_lobe: parameter 'intensity' must be >= 0", false;
    if (!(o.width_deg > 0.f) || !(o.width_x_deg > 0.f) || !(o.width_y_deg > 0.f))
        return error = "specular_lobe: widths must be > 0 degrees", false;
    if (o.theta_deg < 0.f || o.theta_deg > 90.f)
        return error = "specular_lobe: parameter 'theta' must be in 0..90 degrees", false;

    const int n = o.size;
    std::vector<float> paint_px;
    int paint_nc = 0;
    if (paint) {
        const auto& ps = paint->spec();
        if (ps.width <= 0 || ps.height <= 0) return error = "specular_lobe: input 'paint' is empty", false;
        paint_nc = ps.nchannels;
        if (ps.width == n && ps.height == n) {
            paint_px = read_pixels(*paint);
        } else {
            OIIO::ImageBuf r =
                OIIO::ImageBufAlgo::resize(*paint, "", 0.f, OIIO::ROI(0, n, 0, n, 0, 1, 0, paint_nc));
            if (r.has_error()) return error = "specular_lobe: resizing 'paint': " + r.geterror(), false;
            paint_px = read_pixels(r);
        }
        for (float v : paint_px)
            if (!std::isfinite(v)) return error = "specular_lobe: input 'paint' has a NaN/Inf pixel", false;
    }

    const float inv_w = 1.f / (o.width_deg * kDegToRad);
    const float inv_wx = 1.f / (o.width_x_deg * kDegToRad), inv_wy = 1.f / (o.width_y_deg * kDegToRad);
    const float ca = std::cos(o.angle_deg * kDegToRad), sa = std::sin(o.angle_deg * kDegToRad);
    const float theta0 = o.theta_deg * kDegToRad;
    const float arc = o.partial ? wrap360(o.belt_end_deg - o.belt_start_deg) : 360.f;
    std::vector<float> px(size_t(n) * n * 3, 0.f);
    tbb::parallel_for(0, n, [&](int j) {
        const float t = 1.f - 2.f * (j + 0.5f) / n;
        for (int i = 0; i < n; ++i) {
            const float s = 2.f * (i + 0.5f) / n - 1.f;
            const float r2 = s * s + t * t;
            if (r2 > 1.f) continue;
            const float theta = 2.f * std::atan(std::sqrt(r2));
            const float phi = std::atan2(t, s);
            float value = 0.f;
            std::array<float, 3> col = o.color;
            switch (o.shape) {
                case LobeShape::dot: {
                    const float q = theta * inv_w;
                    value = std::exp(-kLn2 * q * q);
                    break;
                }
                case LobeShape::ellipse: {
                    // theta * (cos phi, sin phi) is the half vector's angular offset from the normal; rotate
                    // it into the ellipse's axes.
                    const float ex = theta * std::cos(phi), ey = theta * std::sin(phi);
                    const float qx = (ca * ex + sa * ey) * inv_wx, qy = (-sa * ex + ca * ey) * inv_wy;
                    value = std::exp(-kLn2 * (qx * qx + qy * qy));
                    break;
                }
                case LobeShape::ring:
                case LobeShape::color_belt: {
                    const float q = (theta - theta0) * inv_w;
                    value = std::exp(-kLn2 * q * q);
                    if (o.partial) {
                        const float pos = wrap360(phi / kDegToRad - o.belt_start_deg);
                        if (pos > arc) {
                            value = 0.f;
                        } else if (o.belt_soft_deg > 0.f) {
                            value *= smoothstep01(std::min(pos, arc - pos) / o.belt_soft_deg);
                        }
                    }
                    if (o.shape == LobeShape::color_belt) {
                        const auto hue = render::rotation_to_rgb(phi + o.hue_offset_deg * kDegToRad);
                        for (int c = 0; c < 3; ++c) col[c] *= hue[c];
                    }
                    break;
                }
            }
            float* p = &px[(size_t(j) * n + i) * 3];
            for (int c = 0; c < 3; ++c) p[c] = o.intensity * value * col[c];
            if (paint) {
                const float* q = &paint_px[(size_t(j) * n + i) * paint_nc];
                for (int c = 0; c < 3; ++c) {
                    const float pv = paint_nc >= 3 ? q[c] : q[0];
                    p[c] = mode == PaintMode::add ? p[c] + pv : p[c] * pv;
                }
            }
        }
    });
    out = image_from_pixels(n, n, 3, px);
    return true;
}

bool draw_disc_outline(OIIO::ImageBuf& image, const std::array<float, 3>& color, float thickness_px,
                       const std::vector<float>& rings_deg, std::string& error) {
    const auto& spec = image.spec();
    const int w = spec.width, h = spec.height, nc = spec.nchannels;
    if (w <= 0 || h <= 0 || nc <= 0) return error = "draw_disc_outline: empty image", false;
    if (!(thickness_px > 0.f) || !std::isfinite(thickness_px))
        return error = "draw_disc_outline: thickness must be > 0", false;
    std::vector<float> radii{1.f};
    for (float deg : rings_deg) {
        if (!std::isfinite(deg) || deg < 0.f || deg > 90.f)
            return error = "draw_disc_outline: ring inclinations must be in 0..90 degrees", false;
        radii.push_back(std::tan(0.5f * deg * kDegToRad));
    }
    std::vector<float> px = read_pixels(image);
    const float mean = (color[0] + color[1] + color[2]) / 3.f;
    // Distances are measured in pixels along each axis, so a non-square image gets an elliptical disc with an
    // even line width.
    tbb::parallel_for(0, h, [&](int j) {
        const float t = 1.f - 2.f * (j + 0.5f) / h;
        for (int i = 0; i < w; ++i) {
            const float s = 2.f * (i + 0.5f) / w - 1.f;
            const float r = std::sqrt(s * s + t * t);
            const float px_per_unit = 0.5f * std::min(w, h);
            bool on = false;
            for (float rr : radii) on |= std::abs(r - rr) * px_per_unit <= 0.5f * thickness_px;
            if (!on) continue;
            float* p = &px[(size_t(j) * w + i) * nc];
            if (nc == 1) {
                p[0] = mean;
            } else {
                for (int c = 0; c < std::min(nc, 3); ++c) p[c] = color[c];
            }
        }
    });
    OIIO::ImageBuf result = image_from_pixels(w, h, nc, px);
    image = std::move(result);
    return true;
}

}  // namespace matgraph::nodes
