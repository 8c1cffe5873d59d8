// Normal integration: the FFT / DCT building blocks against direct sums, Frankot–Chellappa and the DCT
// solver on analytic surfaces (sinusoid, tilted plane, peaks, sphere cap, step), the steep-normal clamp, the
// recorded scale, and the Sobel round trip of SPEC section 3.
#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

#include "core/math.h"
#include "nodes/common.h"
#include "nodes/photometric/fft.h"
#include "nodes/photometric/normal_integrate.h"

using namespace matgraph::nodes;
using matgraph::kPiD;

namespace {


// z(x, y) in texels and its gradient, x = column + 0.5, y = rows from the bottom + 0.5 (y up).
struct Field {
    std::vector<double> z, p, q;
};

template <class F>
Field sample(int w, int h, F f) {
    Field out;
    out.z.resize(size_t(w) * h), out.p.resize(out.z.size()), out.q.resize(out.z.size());
    for (int j = 0; j < h; ++j)
        for (int i = 0; i < w; ++i) {
            const size_t k = size_t(j) * w + i;
            f(i + 0.5, h - j - 0.5, out.z[k], out.p[k], out.q[k]);
        }
    return out;
}

Field peaks(int w, int h, double s) {
    return sample(w, h, [=](double x, double y, double& z, double& p, double& q) {
        const double u = x / w * 6 - 3, v = y / h * 6 - 3;
        const double e1 = std::exp(-u * u - (v + 1) * (v + 1)), e2 = std::exp(-u * u - v * v),
                     e3 = std::exp(-(u + 1) * (u + 1) - v * v);
        const double a = 3 * (1 - u) * (1 - u) * e1, c = -e3 / 3, m = u / 5 - u * u * u - std::pow(v, 5);
        z = s * (a - 10 * m * e2 + c);
        p = s * 6 / w *
            (3 * (-2 * (1 - u) - 2 * u * (1 - u) * (1 - u)) * e1 - 10 * ((0.2 - 3 * u * u) - 2 * u * m) * e2 +
             c * (-2 * (u + 1)));
        q = s * 6 / h * (a * (-2 * (v + 1)) - 10 * (-5 * std::pow(v, 4) - 2 * v * m) * e2 + c * (-2 * v));
    });
}

Field sinusoid(int w, int h, double amp, int fx, int fy) {
    return sample(w, h, [=](double x, double y, double& z, double& p, double& q) {
        const double kx = 2 * kPiD * fx / w, ky = 2 * kPiD * fy / h;
        z = amp * std::sin(kx * x) * std::cos(ky * y);
        p = amp * kx * std::cos(kx * x) * std::cos(ky * y);
        q = -amp * ky * std::sin(kx * x) * std::sin(ky * y);
    });
}

Field plane(int w, int h, double a, double b) {
    return sample(
        w, h, [=](double x, double y, double& z, double& p, double& q) { z = a * x + b * y, p = a, q = b; });
}

Field sphere_cap(int w, int h, double r) {
    return sample(w, h, [=](double x, double y, double& z, double& p, double& q) {
        const double dx = x - w / 2.0, dy = y - h / 2.0, rr = dx * dx + dy * dy, cap = 0.9 * r;
        const double rim = std::sqrt(r * r - cap * cap);
        if (rr >= cap * cap) return void((z = rim, p = q = 0));
        z = std::sqrt(r * r - rr);
        p = -dx / z, q = -dy / z;
    });
}

double rmse_zero_mean(const std::vector<double>& a, const std::vector<double>& b) {
    double ma = 0, mb = 0;
    for (size_t i = 0; i < a.size(); ++i) ma += a[i], mb += b[i];
    ma /= double(a.size()), mb /= double(b.size());
    double s = 0;
    for (size_t i = 0; i < a.size(); ++i) s += (a[i] - ma - b[i] + mb) * (a[i] - ma - b[i] + mb);
    return std::sqrt(s / double(a.size()));
}

double integrate_rmse(const Field& f, int w, int h, Integrator m) {
    std::vector<double> z;
    std::string err;
    EXPECT_TRUE(integrate_gradients(f.p, f.q, w, h, m, z, err)) << err;
    return rmse_zero_mean(z, f.z);
}

OIIO::ImageBuf normal_image(const Field& f, int w, int h) {
    std::vector<float> n(size_t(w) * h * 3);
    for (size_t i = 0; i < f.p.size(); ++i) {
        const double l = std::sqrt(f.p[i] * f.p[i] + f.q[i] * f.q[i] + 1);
        n[i * 3] = float(-f.p[i] / l), n[i * 3 + 1] = float(-f.q[i] / l), n[i * 3 + 2] = float(1 / l);
    }
    return image_from_pixels(w, h, 3, n);
}

}  // namespace

TEST(Fft, MatchesDirectDft) {
    for (size_t n : {1, 2, 3, 4, 5, 7, 8, 12, 16, 31, 64, 100}) {
        std::vector<fft::cplx> x(n), X;
        for (size_t i = 0; i < n; ++i) x[i] = {std::sin(0.3 * i + 1), std::cos(1.7 * i) * 0.5};
        X = x;
        fft::Plan plan(n);
        plan.forward(X.data());
        double err = 0;
        for (size_t k = 0; k < n; ++k) {
            fft::cplx s = 0;
            for (size_t j = 0; j < n; ++j)
                s += x[j] * std::polar(1.0, -2 * kPiD * double(j * k % n) / double(n));
            err = std::max(err, std::abs(s - X[k]));
        }
        EXPECT_LT(err, 1e-11) << n;
        plan.inverse(X.data());
        for (size_t i = 0; i < n; ++i) EXPECT_LT(std::abs(X[i] - x[i]), 1e-12) << n;
    }
}

TEST(Fft, DctMatchesDirectSum) {
    for (size_t n : {1, 2, 3, 6, 8, 13, 32}) {
        std::vector<double> a(n), b(n);
        for (size_t i = 0; i < n; ++i) a[i] = std::sin(1.1 * i + 0.2), b[i] = std::cos(0.4 * i) * double(i);
        auto A = a, B = b;
        fft::DctPlan plan(n);
        std::vector<fft::cplx> scratch(n);
        plan.forward2(A.data(), B.data(), scratch.data());
        for (size_t k = 0; k < n; ++k) {
            double sa = 0, sb = 0;
            for (size_t j = 0; j < n; ++j) {
                const double c = std::cos(kPiD * double(k) * (2.0 * double(j) + 1) / (2.0 * double(n)));
                sa += a[j] * c, sb += b[j] * c;
            }
            EXPECT_NEAR(A[k], sa, 1e-11) << n;
            EXPECT_NEAR(B[k], sb, 1e-11) << n;
        }
        plan.inverse2(A.data(), B.data(), scratch.data());
        for (size_t j = 0; j < n; ++j) {
            EXPECT_NEAR(A[j], a[j], 1e-12);
            EXPECT_NEAR(B[j], b[j], 1e-12);
        }
    }
}

TEST(NormalIntegrate, FrankotChellappaExactOnPeriodicSinusoid) {
    for (auto [w, h] : {std::pair{64, 64}, {48, 40}, {45, 27}}) {
        const Field f = sinusoid(w, h, 5.0, 3, 2);
        EXPECT_LT(integrate_rmse(f, w, h, Integrator::fc), 1e-9) << w << "x" << h;
        // The DCT solver's finite differences are close but not exact on the same field.
        const double dct = integrate_rmse(f, w, h, Integrator::dct);
        EXPECT_LT(dct, 0.05) << w << "x" << h;
    }
}

TEST(NormalIntegrate, FrankotChellappaLosesTiltedPlaneDctKeepsIt) {
    // Known failure, documented: a periodic solver cannot represent a mean gradient, so FC returns a flat
    // field (the plane's mean slope is the spectrum's DC term it drops); the DCT solver is exact on planes.
    const int w = 64, h = 48;
    const Field f = plane(w, h, 0.25, -0.4);
    std::vector<double> z;
    std::string err;
    ASSERT_TRUE(integrate_gradients(f.p, f.q, w, h, Integrator::fc, z, err));
    double span = 0;
    for (double v : z) span = std::max(span, std::abs(v));
    EXPECT_LT(span, 1e-9);                                      // flat: the tilt is gone
    EXPECT_GT(integrate_rmse(f, w, h, Integrator::fc), 5.0);    // ~ the plane's own spread
    EXPECT_LT(integrate_rmse(f, w, h, Integrator::dct), 1e-9);  // kept exactly
}

TEST(NormalIntegrate, DctOnPeaks256) {
    const int n = 256;
    const Field f = peaks(n, n, 4.0);  // about 60 texels of relief, slopes up to ~0.9
    double zmin = 1e30, zmax = -1e30;
    for (double v : f.z) zmin = std::min(zmin, v), zmax = std::max(zmax, v);
    ASSERT_GT(zmax - zmin, 40.0);
    const double dct = integrate_rmse(f, n, n, Integrator::dct);
    EXPECT_LT(dct, 0.05);
    // Peaks is not periodic: FC's wrap-around makes it clearly worse.
    EXPECT_GT(integrate_rmse(f, n, n, Integrator::fc), 4 * dct);
}

TEST(NormalIntegrate, SphereCapAndStep) {
    const int n = 96;
    EXPECT_LT(integrate_rmse(sphere_cap(n, n, 40.0), n, n, Integrator::dct), 0.35);
    // A step of 6 texels carried by a 3-texel ramp (slope 2 on columns 46..48): the plateau difference
    // survives integration.
    const Field step = sample(n, n, [&](double x, double, double& z, double& p, double& q) {
        p = (x > 46 && x < 49) ? 2.0 : 0.0;
        z = std::clamp(x - 46.0, 0.0, 3.0) * 2.0;
        q = 0;
    });
    std::vector<double> z;
    std::string err;
    ASSERT_TRUE(integrate_gradients(step.p, step.q, n, n, Integrator::dct, z, err));
    const double lo = z[size_t(n / 2) * n + 5], hi = z[size_t(n / 2) * n + n - 6];
    EXPECT_NEAR(hi - lo, 6.0, 0.06);
}

TEST(NormalIntegrate, SobelRoundTrip) {
    // SPEC 3 Sobel normal (wrap borders) of a tileable height map, integrated back, matches the height.
    const int w = 64, h = 64;
    const float depth = 0.1f;
    std::vector<float> hmap(size_t(w) * h);
    for (int j = 0; j < h; ++j)
        for (int i = 0; i < w; ++i)
            hmap[size_t(j) * w + i] =
                float(0.5 + 0.25 * std::sin(2 * kPiD * i / w) * std::cos(4 * kPiD * j / h) +
                      0.15 * std::cos(2 * kPiD * (i + 2 * j) / w));
    auto at = [&](int i, int j) { return hmap[size_t((j + h) % h) * w + (i + w) % w]; };
    std::vector<float> n(size_t(w) * h * 3);
    for (int j = 0; j < h; ++j)
        for (int i = 0; i < w; ++i) {
            const double sx = (at(i + 1, j - 1) + 2 * at(i + 1, j) + at(i + 1, j + 1)) -
                              (at(i - 1, j - 1) + 2 * at(i - 1, j) + at(i - 1, j + 1));
            // v is up: the row below (j + 1) is lower in v.
            const double sy = (at(i - 1, j - 1) + 2 * at(i, j - 1) + at(i + 1, j - 1)) -
                              (at(i - 1, j + 1) + 2 * at(i, j + 1) + at(i + 1, j + 1));
            const double dhdu = w * sx / 8, dhdv = h * sy / 8;
            const double nx = -depth * dhdu, ny = -depth * dhdv, l = std::sqrt(nx * nx + ny * ny + 1);
            float* o = &n[(size_t(j) * w + i) * 3];
            o[0] = float(nx / l), o[1] = float(ny / l), o[2] = float(1 / l);
        }
    const OIIO::ImageBuf normals = image_from_pixels(w, h, 3, n);
    for (Integrator m : {Integrator::fc, Integrator::dct}) {
        IntegrateOptions opt;
        opt.method = m;
        opt.normalize = true;
        IntegrateResult r;
        std::string err;
        ASSERT_TRUE(normal_integrate(normals, opt, r, err)) << err;
        // Expected texel height: depth * W * h.
        const auto out = read_pixels(r.height);
        std::vector<double> got(out.size()), want(out.size());
        for (size_t i = 0; i < out.size(); ++i) got[i] = out[i] * r.scale, want[i] = depth * w * hmap[i];
        const double range = depth * w * 0.8;
        EXPECT_LT(rmse_zero_mean(got, want), 0.02 * range) << int(m);
        // The recorded depth reproduces the material: scale / W, and heights span 0..1.
        EXPECT_NEAR(r.depth, r.scale / w, 1e-6f);
        EXPECT_NEAR(r.height.spec().get_float_attribute("matgraph:height_scale"), r.scale, 1e-6f);
        EXPECT_NEAR(*std::max_element(out.begin(), out.end()), 1.f, 1e-6f);
        EXPECT_NEAR(*std::min_element(out.begin(), out.end()), 0.f, 1e-6f);
        EXPECT_EQ(r.clamped, 0u);
    }
}

TEST(NormalIntegrate, RawTexelsAndScale) {
    const int w = 40, h = 40;
    const Field f = plane(w, h, 0.5, 0.0);
    IntegrateResult r;
    std::string err;
    ASSERT_TRUE(normal_integrate(normal_image(f, w, h), {}, r, err)) << err;
    EXPECT_EQ(r.scale, 1.f);
    const auto z = read_pixels(r.height);
    EXPECT_NEAR(z[0], 0.f, 1e-4f);                        // minimum at 0
    EXPECT_NEAR(z[w - 1] - z[0], 0.5f * (w - 1), 1e-3f);  // texels
}

TEST(NormalIntegrate, SteepNormalsClampedAndFlagged) {
    const int w = 16, h = 16;
    std::vector<float> n(size_t(w) * h * 3, 0.f);
    for (size_t i = 0; i < size_t(w) * h; ++i) n[i * 3 + 2] = 1.f;
    n[(3 * w + 4) * 3 + 0] = 1.f, n[(3 * w + 4) * 3 + 2] = 0.f;     // horizontal
    n[(8 * w + 8) * 3 + 1] = 0.6f, n[(8 * w + 8) * 3 + 2] = -0.8f;  // back-facing
    n[(10 * w + 2) * 3 + 0] = std::nanf("");                        // not a number
    IntegrateResult r;
    std::string err;
    ASSERT_TRUE(normal_integrate(image_from_pixels(w, h, 3, n), {}, r, err)) << err;
    EXPECT_EQ(r.clamped, 3u);
    const auto fl = read_pixels(r.flags), z = read_pixels(r.height);
    EXPECT_EQ(fl[3 * w + 4], 1.f);
    EXPECT_EQ(fl[8 * w + 8], 1.f);
    EXPECT_EQ(fl[10 * w + 2], 1.f);
    EXPECT_EQ(fl[0], 0.f);
    for (float v : z) ASSERT_TRUE(std::isfinite(v));
    // The clamp limits the slope to n.z = min_nz: a bounded bump, not a spike.
    EXPECT_LT(*std::max_element(z.begin(), z.end()), 40.f);

    std::vector<double> p, q;
    std::vector<unsigned char> flags;
    gradients_from_normals(image_from_pixels(w, h, 3, n), 0.05f, p, q, flags);
    EXPECT_NEAR(std::hypot(p[3 * w + 4], q[3 * w + 4]), std::sqrt(1 - 0.05 * 0.05) / 0.05, 1e-5);
    EXPECT_LT(p[3 * w + 4], 0.0);  // n.x > 0 means the surface falls toward +x
}

TEST(NormalIntegrate, BadInput) {
    IntegrateResult r;
    std::string err;
    EXPECT_FALSE(normal_integrate(image_from_pixels(4, 4, 1, std::vector<float>(16, 0.f)), {}, r, err));
    EXPECT_NE(err.find("3 channels"), std::string::npos) << err;
    EXPECT_FALSE(normal_integrate(OIIO::ImageBuf(), {}, r, err));
    EXPECT_NE(err.find("empty"), std::string::npos) << err;
    std::vector<double> z;
    EXPECT_FALSE(integrate_gradients({1.0}, {1.0, 2.0}, 1, 1, Integrator::dct, z, err));
    Integrator m;
    EXPECT_TRUE(parse_integrator("fc", m));
    EXPECT_EQ(m, Integrator::fc);
    EXPECT_FALSE(parse_integrator("poisson", m));
}
