// matgraph — render/trace/lights.cpp
#include "render/trace/lights.h"
#include "core/math.h"
#include "core/color.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <OpenImageIO/imagebuf.h>

#include "render/image_file.h"

namespace matgraph::render::trace {

namespace {
float luminance(const glm::vec3& c) { return matgraph::luminance(c.x, c.y, c.z); }

// The rectangle corner + [0,1] e1 + [0,1] e2 (e1 orthogonal to e2) as seen from o, for uniform sampling of
// the solid angle it subtends (Urena, Fajardo, King 2013, "An Area-Preserving Parametrization for
// Spherical Rectangles"): a local frame with the rectangle in the plane z = z0 < 0, and the spherical
// rectangle's area S from its four internal angles.
struct SphericalRect {
    glm::vec3 o, x, y, z;
    float x0, x1, y0, y1, z0;
    float b0, b1, k, S;

    bool setup(const glm::vec3& p, const glm::vec3& corner, const glm::vec3& e1, const glm::vec3& e2) {
        o = p;
        const float l1 = glm::length(e1), l2 = glm::length(e2);
        if (!(l1 > 0.f) || !(l2 > 0.f)) return false;
        x = e1 / l1;
        y = e2 / l2;
        z = glm::cross(x, y);
        const glm::vec3 d = corner - p;
        z0 = glm::dot(d, z);
        if (z0 > 0.f) {
            z = -z;
            z0 = -z0;
        }
        if (!(z0 < 0.f)) return false;  // p in the rectangle's plane
        x0 = glm::dot(d, x);
        y0 = glm::dot(d, y);
        x1 = x0 + l1;
        y1 = y0 + l2;
        const glm::vec3 v00(x0, y0, z0), v01(x0, y1, z0), v10(x1, y0, z0), v11(x1, y1, z0);
        const glm::vec3 n0 = glm::normalize(glm::cross(v00, v10)), n1 = glm::normalize(glm::cross(v10, v11)),
                        n2 = glm::normalize(glm::cross(v11, v01)), n3 = glm::normalize(glm::cross(v01, v00));
        auto angle = [](const glm::vec3& a, const glm::vec3& b) { return std::acos(std::clamp(-glm::dot(a, b), -1.f, 1.f)); };
        const float g0 = angle(n0, n1), g1 = angle(n1, n2), g2 = angle(n2, n3), g3 = angle(n3, n0);
        b0 = n0.z;
        b1 = n2.z;
        k = 2.f * kPi - g2 - g3;
        S = g0 + g1 - k;
        return std::isfinite(S) && S > 1e-6f;
    }

    // The point for (u, v) in [0,1)^2; every point has the solid-angle pdf 1 / S.
    glm::vec3 sample(const glm::vec2& u) const {
        const float au = u.x * S + k;
        const float sa = std::sin(au);
        const float fu = std::abs(sa) > 1e-12f ? (std::cos(au) * b0 - b1) / sa : 1e12f;
        float cu = std::copysign(1.f, fu) / std::sqrt(fu * fu + b0 * b0);
        cu = std::clamp(cu, -1.f, 1.f);
        const float xu = std::clamp(-(cu * z0) / std::max(1e-12f, std::sqrt(std::max(0.f, 1.f - cu * cu))), x0, x1);
        const float dd = std::sqrt(xu * xu + z0 * z0);
        const float h0 = y0 / std::sqrt(dd * dd + y0 * y0), h1 = y1 / std::sqrt(dd * dd + y1 * y1);
        const float hv = h0 + u.y * (h1 - h0), hv2 = hv * hv;
        const float yv = hv2 < 1.f - 1e-6f ? std::clamp(hv * dd / std::sqrt(1.f - hv2), y0, y1) : y1;
        return o + xu * x + yv * y + z0 * z;
    }
};

// Solid angles below this (a far or grazing quad) fall back to area sampling, where the spherical
// rectangle's float arithmetic loses precision; sample() and emitted() apply the same rule.
constexpr float kMinSolidAngle = 1e-3f;

// Quads subtending less than this (estimated from their centre) are sampled uniformly in area instead of in
// solid angle. Over so small a cone the area pdf d^2 / (A cos) is nearly constant across the quad, so the
// spherical rectangle's exact uniformity buys little variance, while its set-up (four normalisations and
// four arc cosines per shading point, for the sample and again for the MIS pdf of a BSDF ray that hits the
// light) costs more than the rest of the light sample. Measured with `bench_trace --scenes` against
// solid-angle sampling everywhere, three alternated runs (efficiency = 1 / (time x relative RMSE^2) at 256
// spp): Cornell box +10% (time -8 to -20%, variance +7%), low-poly scene +17% (its light is sampled in area
// everywhere now, at the same variance). 0.05 sr saved less; 0.5 sr and area sampling everywhere lost part of
// it again.
constexpr float kAreaSamplingBelowSr = 0.2f;

// The solid angle quad l subtends from p, estimated from its centre: area x cosine at the light / distance^2,
// the cosine floored at min_cos.
float centre_solid_angle(const Light& l, const glm::vec3& p, float min_cos) {
    const glm::vec3 dc = l.corner + 0.5f * (l.edge1 + l.edge2) - p;
    const float d2 = std::max(glm::dot(dc, dc), 1e-12f);
    const float cl = std::abs(glm::dot(p - l.corner, l.normal)) / std::sqrt(d2);
    return l.area * std::max(cl, min_cos) / d2;
}

// Whether quad light l is sampled uniformly in solid angle from p (then sr is set up) or in area; sample()
// and emitted() both decide here, so the pdfs MIS compares always match.
bool by_solid_angle(const Light& l, const glm::vec3& p, SphericalRect& sr) {
    if (!l.rectangular() || centre_solid_angle(l, p, 0.f) < kAreaSamplingBelowSr) return false;
    return sr.setup(p, l.corner, l.edge1, l.edge2) && sr.S >= kMinSolidAngle;
}

// Index i with cdf[i] <= x < cdf[i+1] (cdf ascending, cdf[0] = 0, cdf[n] = 1).
int find_interval(const float* cdf, int n, float x) {
    const float* it = std::upper_bound(cdf, cdf + n + 1, x);
    return std::clamp(int(it - cdf) - 1, 0, n - 1);
}
}  // namespace

void make_frame(const glm::vec3& n, glm::vec3& t, glm::vec3& b) {
    // Duff et al. 2017: continuous, branch-light orthonormal basis.
    const float s = std::copysign(1.0f, n.z);
    const float a = -1.0f / (s + n.z);
    const float c = n.x * n.y * a;
    t = glm::vec3(1.0f + s * n.x * n.x * a, s * c, -s * n.x);
    b = glm::vec3(c, s + n.y * n.y * a, -n.y);
}

glm::vec3 sample_cone(const glm::vec3& axis, float cos_max, const glm::vec2& u) {
    return sample_cone_by_height(axis, 1.f - cos_max, u);
}

glm::vec3 sample_cone_by_height(const glm::vec3& axis, float one_minus_cos_max, const glm::vec2& u) {
    const float h = u.x * one_minus_cos_max;  // 1 - cos(theta), uniform
    const float cos_t = 1.f - h;
    const float sin_t = std::sqrt(std::max(0.f, h * (2.f - h)));
    const float phi = 2.f * kPi * u.y;
    glm::vec3 t, b;
    make_frame(axis, t, b);
    return glm::normalize(t * (sin_t * std::cos(phi)) + b * (sin_t * std::sin(phi)) + axis * cos_t);
}

// ---------------------------------------------------------------------------------------------------------
Distribution2D::Distribution2D(const std::vector<float>& f, int w, int h) : w_(w), h_(h), func_(f) {
    cond_cdf_.assign(size_t(h) * (w + 1), 0.f);
    row_int_.assign(h, 0.f);
    marg_cdf_.assign(h + 1, 0.f);
    for (int j = 0; j < h; ++j) {
        float* cdf = &cond_cdf_[size_t(j) * (w + 1)];
        double acc = 0.0;
        for (int i = 0; i < w; ++i) {
            acc += std::max(0.f, func_[size_t(j) * w + i]) / double(w);
            cdf[i + 1] = float(acc);
        }
        row_int_[j] = float(acc);
        for (int i = 1; i <= w; ++i) cdf[i] = acc > 0 ? float(cdf[i] / acc) : float(i) / w;
    }
    double acc = 0.0;
    for (int j = 0; j < h; ++j) {
        acc += row_int_[j] / double(h);
        marg_cdf_[j + 1] = float(acc);
    }
    integral_ = float(acc);
    for (int j = 1; j <= h; ++j) marg_cdf_[j] = acc > 0 ? float(marg_cdf_[j] / acc) : float(j) / h;
}

glm::vec2 Distribution2D::sample(const glm::vec2& u, float& pdf) const {
    if (w_ == 0 || integral_ <= 0.f) {
        pdf = 0.f;
        return u;
    }
    const int j = find_interval(marg_cdf_.data(), h_, u.y);
    const float dv = marg_cdf_[j + 1] - marg_cdf_[j];
    const float fv = dv > 0 ? (u.y - marg_cdf_[j]) / dv : 0.5f;
    const float* cdf = &cond_cdf_[size_t(j) * (w_ + 1)];
    const int i = find_interval(cdf, w_, u.x);
    const float du = cdf[i + 1] - cdf[i];
    const float fu = du > 0 ? (u.x - cdf[i]) / du : 0.5f;
    pdf = std::max(0.f, func_[size_t(j) * w_ + i]) / integral_;
    return glm::vec2(std::min((i + fu) / w_, 0.99999994f), std::min((j + fv) / h_, 0.99999994f));
}

float Distribution2D::pdf(const glm::vec2& p) const {
    if (w_ == 0 || integral_ <= 0.f) return 0.f;
    const int i = std::clamp(int(p.x * w_), 0, w_ - 1), j = std::clamp(int(p.y * h_), 0, h_ - 1);
    return std::max(0.f, func_[size_t(j) * w_ + i]) / integral_;
}

// ---------------------------------------------------------------------------------------------------------
Light Light::make_directional(glm::vec3 towards_light, glm::vec3 irradiance, float angular_radius_deg) {
    Light l;
    l.type = Type::directional;
    l.direction = glm::normalize(towards_light);
    l.irradiance = irradiance;
    const float r = std::clamp(angular_radius_deg, 0.f, 90.f) * kPi / 180.f;
    l.cos_max = r > 0.f ? std::cos(r) : 1.f;
    // A cone of uniform radiance L gives E = L * pi * sin^2(radius) on a surface facing it.
    const float s2 = 1.f - l.cos_max * l.cos_max;
    l.radiance = s2 > 0.f ? irradiance / (kPi * s2) : irradiance;
    return l;
}

Light Light::make_sphere(glm::vec3 center, float radius, glm::vec3 radiance) {
    Light l;
    l.type = Type::sphere;
    l.center = center;
    l.radius = radius;
    l.radiance = radiance;
    return l;
}

Light Light::make_quad(glm::vec3 corner, glm::vec3 edge1, glm::vec3 edge2, glm::vec3 radiance, bool two_sided) {
    Light l;
    l.type = Type::quad;
    l.corner = corner;
    l.edge1 = edge1;
    l.edge2 = edge2;
    const glm::vec3 c = glm::cross(edge1, edge2);
    l.area = glm::length(c);
    l.normal = l.area > 0.f ? c / l.area : glm::vec3(0, -1, 0);
    l.radiance = radiance;
    l.two_sided = two_sided;
    return l;
}

float Light::weight() const {
    switch (type) {
    case Type::directional: return luminance(irradiance);
    case Type::sphere: return luminance(radiance) * kPi * radius * radius * 4.f;
    case Type::quad: return luminance(radiance) * area * (two_sided ? 2.f : 1.f);
    }
    return 0.f;
}

float Light::selection_weight(const glm::vec3& p, const glm::vec3& n) const {
    switch (type) {
    case Type::directional: {
        // The cone's highest cosine over the normal: cos(max(0, angle to the axis - angular radius)).
        const float c = std::clamp(glm::dot(direction, n), -1.f, 1.f);
        const float r = cos_max < 1.f ? std::acos(std::clamp(cos_max, -1.f, 1.f)) : 0.f;
        const float a = std::max(0.f, std::acos(c) - r);
        const float cb = a >= 0.5f * kPi ? 0.f : std::cos(a);
        return luminance(irradiance) * cb;
    }
    case Type::sphere: {
        const glm::vec3 dc = center - p;
        const float d2 = glm::dot(dc, dc);
        if (d2 <= radius * radius) return luminance(radiance) * kPi;
        // Without branches on the cosine: every vertex weighs every light, and whether a sphere is below
        // the horizon is a coin toss for the branch predictor.
        const float inv_d = 1.f / std::sqrt(d2);
        const float sin_m = std::min(1.f, radius * inv_d),
                    cos_m = std::sqrt(std::max(0.f, 1.f - sin_m * sin_m));
        const float c = glm::dot(dc, n) * inv_d;
        // cos(angle - angular radius) bounds the cosine over the disc the sphere covers.
        const float s = std::sqrt(std::max(0.f, 1.f - c * c));
        const float cb = std::clamp(c * cos_m + s * sin_m, 0.f, 1.f);
        const float w = luminance(radiance) * 2.f * kPi * std::max(1e-6f, 1.f - cos_m) * std::max(cb, 1e-3f);
        return c < -sin_m ? 0.f : w;
    }
    case Type::quad: {
        const float side = glm::dot(p - corner, normal);
        if (!two_sided && side <= 0.f) return 0.f;
        const glm::vec3 q[4] = {corner, corner + edge1, corner + edge1 + edge2, corner + edge2};
        float cb = 0.f;
        for (const glm::vec3& c : q) {
            const glm::vec3 v = c - p;
            const float l = glm::length(v);
            if (l > 0.f) cb = std::max(cb, glm::dot(v, n) / l);
        }
        if (cb <= 0.f) return 0.f;  // a convex quad with every corner below the horizon is below it
        // Solid angle from the centre (capped at a hemisphere), but never 0 while the quad is in front.
        const float omega = std::min(2.f * kPi, centre_solid_angle(*this, p, 1e-3f));
        return luminance(radiance) * omega * std::min(1.f, cb);
    }
    }
    return 0.f;
}

float Light::sphere_cone_height(float d2, float& cos_m) const {
    const float sin2 = std::min(1.f, radius * radius / d2);
    cos_m = std::sqrt(1.f - sin2);
    return sin2 / (1.f + cos_m);
}

bool Light::sample(const glm::vec3& p, const glm::vec2& u, LightSample& out) const {
    switch (type) {
    case Type::directional:
        out.dist = INFINITY;
        if (cos_max >= 1.f) {
            out.wi = direction;
            out.radiance = irradiance;
            out.pdf = 1.f;
            out.delta = true;
        } else {
            out.wi = sample_cone(direction, cos_max, u);
            out.radiance = radiance;
            out.pdf = 1.f / (2.f * kPi * (1.f - cos_max));
            out.delta = false;
        }
        return true;
    case Type::sphere: {
        const glm::vec3 dc = center - p;
        const float d2 = glm::dot(dc, dc);
        if (d2 <= radius * radius * 1.0001f) return false;
        const float d = std::sqrt(d2);
        float cos_m;
        const float h = sphere_cone_height(d2, cos_m);
        out.wi = sample_cone_by_height(dc / d, h, u);
        float t;
        if (!intersect(p, out.wi, INFINITY, t)) t = d * cos_m;  // grazing: the tangent distance
        out.dist = t;
        out.radiance = radiance;
        out.pdf = 1.f / (2.f * kPi * std::max(1e-12f, h));
        out.delta = false;
        return true;
    }
    case Type::quad: {
        // Uniform in the solid angle the quad subtends (a parallelogram that is not a rectangle, or a small
        // solid angle: uniform in area; see by_solid_angle).
        SphericalRect sr;
        const bool by_angle = by_solid_angle(*this, p, sr);
        const glm::vec3 q = by_angle ? sr.sample(u) : corner + u.x * edge1 + u.y * edge2;
        const glm::vec3 dq = q - p;
        const float d2 = glm::dot(dq, dq);
        if (d2 <= 0.f) return false;
        const float d = std::sqrt(d2);
        out.wi = dq / d;
        const float cl = -glm::dot(out.wi, normal);
        if (cl <= 1e-7f && !(two_sided && cl < -1e-7f)) return false;
        out.dist = d;
        out.radiance = radiance;
        out.pdf = by_angle ? 1.f / sr.S : d2 / (area * std::abs(cl));
        out.delta = false;
        return true;
    }
    }
    return false;
}

glm::vec3 Light::emitted(const glm::vec3& p, const glm::vec3& d, float t, float& pdf) const {
    pdf = 0.f;
    switch (type) {
    case Type::directional:
        if (cos_max >= 1.f || glm::dot(d, direction) < cos_max) return glm::vec3(0.f);
        pdf = 1.f / (2.f * kPi * (1.f - cos_max));
        return radiance;
    case Type::sphere: {
        const glm::vec3 dc = center - p;
        const float d2 = glm::dot(dc, dc);
        float cos_m;
        const float h = sphere_cone_height(d2, cos_m);
        pdf = d2 > radius * radius ? 1.f / (2.f * kPi * std::max(1e-12f, h)) : 0.f;
        return radiance;
    }
    case Type::quad: {
        const float cl = -glm::dot(d, normal);
        if (cl <= 0.f && !two_sided) return glm::vec3(0.f);
        SphericalRect sr;
        pdf = by_solid_angle(*this, p, sr) ? 1.f / sr.S : t * t / (area * std::max(1e-7f, std::abs(cl)));
        return radiance;
    }
    }
    return glm::vec3(0.f);
}

// ---------------------------------------------------------------------------------------------------------
Environment Environment::constant(glm::vec3 radiance) {
    Environment e;
    e.active_ = true;
    e.constant_ = radiance;
    return e;
}

Environment Environment::from_pixels(std::vector<float> rgb, int width, int height, float intensity, float rotation_deg) {
    Environment e;
    e.active_ = true;
    e.w_ = width;
    e.h_ = height;
    e.rotation_ = rotation_deg * kPi / 180.f;
    for (auto& v : rgb) v = std::isfinite(v) ? std::max(0.f, v * intensity) : 0.f;
    e.map_ = std::move(rgb);
    // Importance: luminance times sin(theta) (the lat-long area element), row j at theta = pi (j+0.5)/h.
    // The distribution's rows run with v = 0 at the zenith, matching image rows.
    std::vector<float> f(size_t(width) * height);
    for (int j = 0; j < height; ++j) {
        const float s = std::sin(kPi * (j + 0.5f) / height);
        for (int i = 0; i < width; ++i) {
            const float* px = &e.map_[(size_t(j) * width + i) * 3];
            // A small floor keeps every direction reachable, so MIS never sees a zero pdf where radiance is not 0.
            f[size_t(j) * width + i] = (luminance(glm::vec3(px[0], px[1], px[2])) + 1e-6f) * s;
        }
    }
    e.dist_ = Distribution2D(f, width, height);
    return e;
}

bool Environment::load_latlong(const std::filesystem::path& file, float intensity, float rotation_deg, Environment& out,
                               std::string& error) {
    if (!check_image_file(file, error)) return (error = "environment: " + error), false;  // budget first
    OIIO::ImageBuf buf(file.string());
    if (!buf.read(0, 0, true, OIIO::TypeDesc::FLOAT)) {
        error = "environment '" + file.string() + "': " + buf.geterror();
        return false;
    }
    const OIIO::ImageSpec& spec = buf.spec();
    if (spec.width < 2 || spec.height < 1) {
        error = "environment '" + file.string() + "': image is too small";
        return false;
    }
    std::vector<float> px(size_t(spec.width) * spec.height * spec.nchannels);
    buf.get_pixels(buf.roi(), OIIO::TypeDesc::FLOAT, px.data());
    std::vector<float> rgb(size_t(spec.width) * spec.height * 3);
    for (size_t k = 0; k < size_t(spec.width) * spec.height; ++k)
        for (int c = 0; c < 3; ++c) rgb[k * 3 + c] = px[k * spec.nchannels + std::min(c, spec.nchannels - 1)];
    out = from_pixels(std::move(rgb), spec.width, spec.height, intensity, rotation_deg);
    return true;
}

glm::vec2 Environment::dir_to_uv(const glm::vec3& d) const {
    float u = 0.5f + (std::atan2(d.x, -d.z) - rotation_) / (2.f * kPi);
    u -= std::floor(u);
    const float v = std::acos(std::clamp(d.y, -1.f, 1.f)) / kPi;
    return glm::vec2(u, v);
}

glm::vec3 Environment::uv_to_dir(const glm::vec2& uv) const {
    const float phi = (uv.x - 0.5f) * 2.f * kPi + rotation_;
    const float theta = uv.y * kPi;
    const float st = std::sin(theta);
    return glm::vec3(st * std::sin(phi), std::cos(theta), -st * std::cos(phi));
}

glm::vec3 Environment::texel(const glm::vec2& uv) const {
    const int i = std::clamp(int(uv.x * w_), 0, w_ - 1), j = std::clamp(int(uv.y * h_), 0, h_ - 1);
    const float* px = &map_[(size_t(j) * w_ + i) * 3];
    return glm::vec3(px[0], px[1], px[2]);
}

// The map's pdf per unit area of [0,1)^2 over the lat-long Jacobian 2 pi^2 sin(theta); sin(theta) from d
// itself, not from v (sin(acos(y)) is the same number at the price of one more transcendental).
float Environment::map_pdf(const glm::vec3& d, const glm::vec2& uv) const {
    const float st = std::sqrt(std::max(0.f, 1.f - d.y * d.y));
    if (st <= 1e-6f) return 0.f;
    return dist_.pdf(uv) / (2.f * kPi * kPi * st);
}

glm::vec3 Environment::eval(const glm::vec3& d) const {
    if (!active_) return glm::vec3(0.f);
    if (map_.empty()) return constant_;
    return texel(dir_to_uv(d));
}

bool Environment::sample(const glm::vec2& u, glm::vec3& wi, glm::vec3& radiance, float& pdf) const {
    if (!active_) return false;
    if (map_.empty()) {
        // Uniform sphere.
        const float z = 1.f - 2.f * u.x, r = std::sqrt(std::max(0.f, 1.f - z * z)), phi = 2.f * kPi * u.y;
        wi = glm::vec3(r * std::cos(phi), z, r * std::sin(phi));
        radiance = constant_;
        pdf = 1.f / (4.f * kPi);
        return true;
    }
    float pa;
    const glm::vec2 uv = dist_.sample(u, pa);
    const float st = std::sin(uv.y * kPi);
    if (pa <= 0.f || st <= 1e-6f) return false;
    wi = uv_to_dir(uv);
    pdf = pa / (2.f * kPi * kPi * st);
    // The texel the sample was drawn in, whose pdf that is (not the direction mapped back onto the map).
    radiance = texel(uv);
    return true;
}

float Environment::pdf(const glm::vec3& d) const {
    if (!active_) return 0.f;
    if (map_.empty()) return 1.f / (4.f * kPi);
    return map_pdf(d, dir_to_uv(d));
}

glm::vec3 Environment::eval_and_pdf_at(const glm::vec3& n, const glm::vec3& d, float& pdf) const {
    if (!active_) {
        pdf = 0.f;
        return glm::vec3(0.f);
    }
    if (map_.empty()) {
        pdf = pdf_at(n, d);
        return constant_;
    }
    const glm::vec2 uv = dir_to_uv(d);
    pdf = map_pdf(d, uv);
    return texel(uv);
}

bool Environment::sample_at(const glm::vec3& n, const glm::vec2& u, glm::vec3& wi, glm::vec3& radiance, float& pdf) const {
    if (!active_) return false;
    if (!map_.empty()) return sample(u, wi, radiance, pdf);
    // Cosine-weighted about n: uniform on the disc (sqrt radius), lifted to the hemisphere.
    const float r = std::sqrt(u.x), phi = 2.f * kPi * u.y;
    const float z = std::sqrt(std::max(0.f, 1.f - u.x));
    if (z <= 0.f) return false;
    glm::vec3 t, b;
    make_frame(n, t, b);
    wi = glm::normalize(t * (r * std::cos(phi)) + b * (r * std::sin(phi)) + n * z);
    radiance = constant_;
    pdf = z / kPi;
    return true;
}

float Environment::pdf_at(const glm::vec3& n, const glm::vec3& d) const {
    if (!active_) return 0.f;
    if (!map_.empty()) return pdf(d);
    return std::max(0.f, glm::dot(n, d)) / kPi;
}

float Environment::selection_weight() const {
    if (!active_) return 0.f;
    if (map_.empty()) return luminance(constant_) * kPi;
    // integral = mean over [0,1]^2 of luminance * sin(theta); the integral over the sphere is 2 pi^2 times
    // that, and an unoccluded surface under a uniform sky receives a quarter of it.
    return 0.5f * kPi * kPi * dist_.integral();
}

float Environment::weight() const {
    if (!active_) return 0.f;
    if (map_.empty()) return luminance(constant_) * kPi;
    return dist_.integral() * kPi;  // not physical units, comparable to the other lights' weights
}

double quad_irradiance_per_radiance(const glm::dvec3& p, const glm::dvec3& n, const Light& quad) {
    const glm::dvec3 c(quad.corner), e1(quad.edge1), e2(quad.edge2);
    const glm::dvec3 q[4] = {c - p, c + e1 - p, c + e1 + e2 - p, c + e2 - p};
    std::vector<glm::dvec3> poly;
    for (int k = 0; k < 4; ++k) {  // Sutherland-Hodgman against the plane n . x = 0
        const glm::dvec3 &a = q[k], &b = q[(k + 1) % 4];
        const double da = glm::dot(n, a), db = glm::dot(n, b);
        if (da > 0) poly.push_back(a);
        if ((da > 0) != (db > 0)) poly.push_back(a + (b - a) * (da / (da - db)));
    }
    double sum = 0;
    for (size_t k = 0; k < poly.size(); ++k) {
        const glm::dvec3 a = glm::normalize(poly[k]), b = glm::normalize(poly[(k + 1) % poly.size()]);
        const glm::dvec3 x = glm::cross(a, b);
        const double lx = glm::length(x);
        if (lx > 0) sum += std::acos(std::clamp(glm::dot(a, b), -1.0, 1.0)) * glm::dot(n, x / lx);
    }
    return 0.5 * std::abs(sum);
}

}  // namespace matgraph::render::trace
