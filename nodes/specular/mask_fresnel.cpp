#include "nodes/specular/mask_fresnel.h"

#include <algorithm>
#include <atomic>
#include <cmath>

#include <tbb/parallel_for.h>

#include "core/color.h"
#include "nodes/common.h"
#include "nodes/specular/pixel_buffers.h"

namespace matgraph::nodes {

namespace {
bool check_levels(const Levels& l, const char* which, std::string& error) {
    if (!std::isfinite(l.brightness) || !std::isfinite(l.contrast) || l.contrast < 0.f) {
        error =
            std::string("mask_fresnel: ") + which + " brightness/contrast must be finite with contrast >= 0";
        return false;
    }
    return true;
}
}  // namespace

float apply_levels(float y, const Levels& l) {
    float v = std::clamp((y - 0.5f) * l.contrast + 0.5f + l.brightness, 0.f, 1.f);
    return l.invert ? 1.f - v : v;
}

void luminance_percentiles(const OIIO::ImageBuf& img, float& low, float& high) {
    const OIIO::ImageSpec& spec = img.spec();
    const size_t n = size_t(spec.width) * spec.height;
    const int nc = spec.nchannels;
    low = 0.f;
    high = 1.f;
    if (n == 0 || nc <= 0) return;
    std::vector<float> copy;
    const float* src = contiguous_float_pixels(img);
    if (!src) {
        copy = read_pixels(img);
        src = copy.data();
    }
    const size_t stride = std::max<size_t>(1, n / 262144);
    std::vector<float> lum;
    lum.reserve(n / stride + 1);
    for (size_t i = 0; i < n; i += stride) {
        const float y = matgraph::luminance(src + i * nc, nc);
        if (std::isfinite(y)) lum.push_back(y);
    }
    if (lum.empty()) return;
    auto at = [&](double q) {
        const size_t k = std::min(lum.size() - 1, size_t(q * double(lum.size() - 1)));
        std::nth_element(lum.begin(), lum.begin() + k, lum.end());
        return lum[k];
    };
    low = at(0.01);
    high = at(0.99);
}

bool mask_fresnel_init(const OIIO::ImageBuf& diffuse, const Levels& ml, const Levels& fl,
                       OIIO::ImageBuf& mask, OIIO::ImageBuf& fresnel, std::string& error, bool normalize) {
    const OIIO::ImageSpec& spec = diffuse.spec();
    const int w = spec.width, h = spec.height, nc = spec.nchannels;
    if (w <= 0 || h <= 0 || nc <= 0) return error = "mask_fresnel: diffuse image is empty", false;
    if (!check_levels(ml, "mask", error) || !check_levels(fl, "fresnel", error)) return false;

    // This node is re-run on every slider move: read float pixels in place when the buffer allows it, and
    // write straight into the output buffers.
    std::vector<float> copy;
    const float* src = contiguous_float_pixels(diffuse);
    if (!src) {
        copy = read_pixels(diffuse);
        src = copy.data();
    }
    // A flat image has no range to stretch: leave its luminance as it is rather than divide by ~0.
    float lum_low = 0.f, lum_scale = 1.f;
    if (normalize) {
        float hi = 1.f;
        luminance_percentiles(diffuse, lum_low, hi);
        if (hi - lum_low > 1e-6f) lum_scale = 1.f / (hi - lum_low);
        else lum_low = 0.f;
    }
    OIIO::ImageBuf m = new_float_image(w, h, 1);
    OIIO::ImageBuf f = new_float_image(w, h, 1);
    float* mp = contiguous_float_pixels(m);
    float* fp = contiguous_float_pixels(f);
    std::atomic<int> bad_row{-1};
    tbb::parallel_for(0, h, [&](int y) {
        const float* row = src + size_t(y) * w * nc;
        float* mr = mp + size_t(y) * w;
        float* fr = fp + size_t(y) * w;
        bool bad = false;
        for (int x = 0; x < w; ++x) {
            const float* p = row + size_t(x) * nc;
            const float lum = (matgraph::luminance(p, nc) - lum_low) * lum_scale;
            bad |= !std::isfinite(lum);
            mr[x] = apply_levels(lum, ml);
            fr[x] = apply_levels(lum, fl);
        }
        if (bad) {
            int expected = -1;
            bad_row.compare_exchange_strong(expected, y);
        }
    });
    if (bad_row.load() >= 0)
        return error = "mask_fresnel: diffuse image has a NaN/Inf pixel (row " +
                       std::to_string(bad_row.load()) + ")",
               false;
    mask = std::move(m);
    fresnel = std::move(f);
    return true;
}

}  // namespace matgraph::nodes
