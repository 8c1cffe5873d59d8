// matgraph — tests/render/test_brdf_util.h: synthetic specular maps and materials for the BRDF tests.
#pragma once

#include <cmath>
#include <memory>
#include <random>

#include <glm/glm.hpp>
#include <OpenImageIO/imagebuf.h>

#include "render/material.h"
#include "render/parabolic.h"
#include "support/test_support.h"

namespace matgraph::test {

/// Regularised upper incomplete gamma Q(a, x) (the p-value of a chi-square statistic 2x with 2a degrees of
/// freedom): series below a + 1, continued fraction (Lentz) above.
inline double gamma_q(double a, double x) {
    if (x <= 0) return 1.0;
    const double gln = std::lgamma(a);
    if (x < a + 1) {
        double sum = 1.0 / a, term = sum, ap = a;
        for (int n = 0; n < 100000; ++n) {
            ap += 1;
            term *= x / ap;
            sum += term;
            if (std::fabs(term) < std::fabs(sum) * 1e-15) break;
        }
        return 1.0 - sum * std::exp(-x + a * std::log(x) - gln);
    }
    const double tiny = 1e-300;
    double b = x + 1 - a, c = 1 / tiny, d = 1 / b, h = d;
    for (int i = 1; i < 100000; ++i) {
        const double an = -i * (i - a);
        b += 2;
        d = an * d + b;
        if (std::fabs(d) < tiny) d = tiny;
        c = b + an / c;
        if (std::fabs(c) < tiny) c = tiny;
        d = 1 / d;
        const double del = d * c;
        h *= del;
        if (std::fabs(del - 1) < 1e-15) break;
    }
    return std::exp(-x + a * std::log(x) - gln) * h;
}

/// A parabolic map n x n with an RGB gaussian dot at disc point (cs, ct) of width sigma (in disc units),
/// anisotropic when sx != sy.
inline render::ImagePtr gaussian_lobe(int n, float cs, float ct, float sx, float sy,
                                      glm::vec3 colour = glm::vec3(1.0f)) {
    auto img = make_image(n, n, 3, [&](int x, int y, int c) {
        const float a = (x + 0.5f) / n, b = 1.0f - (y + 0.5f) / n;
        const float s = 2 * a - 1 - cs, t = 2 * b - 1 - ct;
        return colour[c] * std::exp(-0.5f * (s * s / (sx * sx) + t * t / (sy * sy)));
    });
    return std::make_shared<const OIIO::ImageBuf>(std::move(img));
}

/// A deliberately non-symmetric "painted" map: two blobs of different colours plus a faint stripe.
inline render::ImagePtr painted_map(int n) {
    auto img = make_image(n, n, 3, [&](int x, int y, int c) {
        const float a = (x + 0.5f) / n, b = 1.0f - (y + 0.5f) / n;
        const float s = 2 * a - 1, t = 2 * b - 1;
        const float d1 = (s - 0.25f) * (s - 0.25f) + (t - 0.1f) * (t - 0.1f);
        const float d2 = (s + 0.3f) * (s + 0.3f) + (t + 0.35f) * (t + 0.35f);
        const float col1[3] = {1.0f, 0.6f, 0.2f}, col2[3] = {0.2f, 0.5f, 1.0f};
        float v = col1[c] * std::exp(-d1 / 0.02f) + 0.7f * col2[c] * std::exp(-d2 / 0.05f);
        if (std::fabs(s - 0.5f * t) < 0.05f) v += 0.1f;
        return v;
    });
    return std::make_shared<const OIIO::ImageBuf>(std::move(img));
}

/// Uniform direction on the sphere.
inline glm::vec3 random_sphere(std::mt19937& rng) {
    std::uniform_real_distribution<float> U(0.f, 1.f);
    const float z = 2 * U(rng) - 1, phi = 6.2831853f * U(rng);
    const float r = std::sqrt(std::max(0.f, 1 - z * z));
    return glm::vec3(r * std::cos(phi), r * std::sin(phi), z);
}

inline glm::vec3 spherical(float theta, float phi) {
    return glm::vec3(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi), std::cos(theta));
}

}  // namespace matgraph::test
