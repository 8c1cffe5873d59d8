// matgraph — render/brdf.cpp: Eq. 3 (SPEC section 4): eval, sampling through rotation and tilt, pdf.
#include "render/brdf.h"

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "core/color.h"
#include "core/math.h"
#include "render/shading.h"
#include "render/tilt.h"

namespace matgraph::render {

namespace {

inline float pos(float x) { return x > 0.0f ? x : 0.0f; }  // NaN -> 0
inline float unit01(float x) { return x > 0.0f ? (x < 1.0f ? x : 1.0f) : 0.0f; }
inline bool finite3(const glm::vec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }
// Lobe-selection weights use the luminance of the non-negative part: a slightly negative filtered texel
// must not take weight away from the other channels.
inline float luminance(const glm::vec3& c) { return luminance_nonnegative(c.x, c.y, c.z); }

inline float schlick(float r0, float c) {
    const float m = 1.0f - unit01(c);
    const float m2 = m * m;
    return r0 + (1.0f - r0) * m2 * m2 * m;
}

// The tilted (H_T) and rotated-and-tilted (H_RT) half vectors of a unit half vector H with H.z > 0.
struct HalfVectors {
    glm::vec3 ht, hrt;
};

inline HalfVectors tilt_and_rotate(const Eq3Brdf& f, const glm::vec3& h) {
    const float sin_t = std::sqrt(pos(h.x * h.x + h.y * h.y));
    // phi is undefined at the pole; atan2(0, 0) = 0 is the convention.
    const float cphi = sin_t > 1e-7f ? h.x / sin_t : 1.0f;
    const float sphi = sin_t > 1e-7f ? h.y / sin_t : 0.0f;
    HalfVectors out;
    float st = sin_t, ct = h.z;
    if (f.tilt) {
        const float tt = f.tilt->apply(std::atan2(sin_t, h.z));
        st = std::sin(tt);
        ct = std::cos(tt);
        out.ht = glm::vec3(st * cphi, st * sphi, ct);
    } else {
        out.ht = h;
    }
    if (f.rotation_sin != 0.0f || f.rotation_cos != 1.0f) {
        const float cr = f.rotation_cos, sr = f.rotation_sin;
        out.hrt = glm::vec3(st * (cphi * cr - sphi * sr), st * (sphi * cr + cphi * sr), ct);
    } else {
        out.hrt = out.ht;
    }
    return out;
}

// scale * mask * sum_k w_k S_k(H_RT) * F(L.H_T), and the geometry denominator a + b - ab. Zero where either
// direction is at or below the horizon.
inline glm::vec3 specular_numerator(const Eq3Brdf& f, const glm::vec3& wo, const glm::vec3& wi, float& a,
                                    float& denom) {
    a = wi.z, denom = 1.0f;
    float b = wo.z;
    if (!(a > 0.0f) || !(b > 0.0f) || f.lobe_count <= 0) return glm::vec3(0.0f);
    const float amp = pos(f.specular_scale) * pos(f.mask);
    if (!(amp > 0.0f) || !std::isfinite(amp)) return glm::vec3(0.0f);
    a = std::min(a, 1.0f), b = std::min(b, 1.0f);
    glm::vec3 h = wi + wo;
    const float l2 = glm::dot(h, h);
    if (!(l2 > 1e-30f) || !std::isfinite(l2)) return glm::vec3(0.0f);
    h *= 1.0f / std::sqrt(l2);
    const HalfVectors hv = tilt_and_rotate(f, h);
    glm::vec3 s(0.0f);
    const int n = std::min(f.lobe_count, kMaxLobesPerPoint);
    const glm::vec2 ab = SpecularMapTable::disc_ab(hv.hrt);  // one parabolic mapping for every lobe
    for (int k = 0; k < n; ++k) {
        const float w = pos(f.weights[size_t(k)]);
        if (w > 0.0f && f.maps[size_t(k)]) s += w * f.maps[size_t(k)]->lookup_ab(ab);
    }
    const float F = schlick(unit01(f.r0), glm::dot(wi, hv.ht));
    denom = a + b - a * b;  // >= max(a, b) > 0 for a, b in (0, 1]
    glm::vec3 out = amp * F * s;
    return finite3(out) ? out : glm::vec3(0.0f);
}

inline glm::vec3 safe_diffuse(const Eq3Brdf& f) {
    glm::vec3 d(pos(f.diffuse.x), pos(f.diffuse.y), pos(f.diffuse.z));
    return finite3(d) ? d : glm::vec3(0.0f);
}

// How sample() splits between the lobes for a given wo: the probability of the specular branch and the
// probability of each specular map within it. Shared by sample() and pdf() so that both agree exactly.
struct Mixture {
    float p_spec = 0.0f;
    std::array<float, kMaxLobesPerPoint> q{};
};

inline Mixture mixture(const Eq3Brdf& f, const glm::vec3& wo) {
    Mixture m;
    const float diff = luminance(safe_diffuse(f));
    float spec = 0.0f;
    const float b = wo.z;
    const float amp = pos(f.specular_scale) * pos(f.mask);
    if (b > 0.0f && f.lobe_count > 0 && amp > 0.0f && std::isfinite(amp)) {
        float sum = 0.0f;
        const int n = std::min(f.lobe_count, kMaxLobesPerPoint);
        for (int k = 0; k < n; ++k) {
            const SpecularMapTable* t = f.maps[size_t(k)];
            const float e = (t ? pos(f.weights[size_t(k)]) * t->luminance_integral() : 0.0f);
            m.q[size_t(k)] = std::isfinite(e) ? e : 0.0f;
            sum += m.q[size_t(k)];
        }
        if (sum > 0.0f) {
            for (int k = 0; k < n; ++k) m.q[size_t(k)] /= sum;
            // Albedo of a lobe near the normal: integral of S over H, times F, times the 4 (V.H) of the
            // half-vector change of variables and the geometry term a/(a+b-ab) at a = b.
            const float bb = std::min(b, 1.0f);
            spec = amp * sum * schlick(unit01(f.r0), bb) * 4.0f * bb / (2.0f - bb);
            if (!std::isfinite(spec)) spec = 1e30f;
        }
    }
    if (spec > 0.0f && diff > 0.0f)
        m.p_spec = std::clamp(spec / (spec + diff), 0.05f, 0.95f);
    else
        m.p_spec = spec > 0.0f ? 1.0f : 0.0f;
    return m;
}

// Solid-angle pdf of the specular branch producing wi (given the lobe choice probabilities).
inline float specular_pdf(const Eq3Brdf& f, const Mixture& m, const glm::vec3& wo, const glm::vec3& wi) {
    if (!(wo.z > 0.0f) || !(wi.z > 0.0f)) return 0.0f;
    glm::vec3 h = wo + wi;
    const float l2 = glm::dot(h, h);
    if (!(l2 > 1e-30f) || !std::isfinite(l2)) return 0.0f;
    h *= 1.0f / std::sqrt(l2);
    const float wo_h = glm::dot(wo, h);
    if (!(wo_h > 0.0f)) return 0.0f;
    const float sin_t = std::sqrt(pos(h.x * h.x + h.y * h.y));
    const float cphi = sin_t > 1e-7f ? h.x / sin_t : 1.0f;
    const float sphi = sin_t > 1e-7f ? h.y / sin_t : 0.0f;
    float st = sin_t, ct = h.z, jac = 1.0f;
    if (f.tilt) {
        const float theta = std::atan2(sin_t, h.z);
        const float tt = f.tilt->apply(theta);
        st = std::sin(tt), ct = std::cos(tt);
        // d(omega')/d(omega) of (theta, phi) -> (T(theta), phi + rotation): sin T(theta) T'(theta) / sin theta.
        jac = st * f.tilt->derivative(theta) / std::max(sin_t, 1e-6f);
    }
    const float cr = f.rotation_cos, sr = f.rotation_sin;
    const glm::vec3 hp(st * (cphi * cr - sphi * sr), st * (sphi * cr + cphi * sr), ct);
    float p = 0.0f;
    const int n = std::min(f.lobe_count, kMaxLobesPerPoint);
    for (int k = 0; k < n; ++k)
        if (m.q[size_t(k)] > 0.0f) p += m.q[size_t(k)] * f.maps[size_t(k)]->pdf_half(hp);
    const float out = p * jac / (4.0f * wo_h);
    return std::isfinite(out) ? out : 0.0f;
}

// sin and cos of |x| <= pi/4 from their Taylor series to x^9 and x^10: the first terms left out are below
// 2e-9, under float's rounding. The concentric map's angles never leave that range, and libm's sincosf
// was a sixth of the cost of a Lambert sample.
inline void sincos_quarter(float x, float& s, float& c) {
    const float x2 = x * x;
    s = x * (1.f + x2 * (-1.f / 6.f + x2 * (1.f / 120.f + x2 * (-1.f / 5040.f + x2 * (1.f / 362880.f)))));
    c = 1.f + x2 * (-0.5f +
                    x2 * (1.f / 24.f + x2 * (-1.f / 720.f + x2 * (1.f / 40320.f + x2 * (-1.f / 3628800.f)))));
}

}  // namespace

glm::vec3 sample_cosine_hemisphere(const glm::vec2& u) {
    const float a = 2.f * u.x - 1.f, c = 2.f * u.y - 1.f;
    if (a == 0.f && c == 0.f) return {0.f, 0.f, 1.f};
    float x, y, s, co;
    if (std::abs(a) > std::abs(c)) {
        sincos_quarter((kPi / 4.f) * (c / a), s, co);  // phi = pi/4 c/a
        x = a * co;
        y = a * s;
    } else {
        sincos_quarter((kPi / 4.f) * (a / c), s, co);  // phi = pi/2 - pi/4 a/c: cos and sin swap
        x = c * s;
        y = c * co;
    }
    return {x, y, std::sqrt(std::max(0.f, 1.f - x * x - y * y))};
}

void Eq3Brdf::set_rotation(float radians) {
    rotation_cos = std::cos(radians);
    rotation_sin = std::sin(radians);
}

float Eq3Brdf::rotation() const { return std::atan2(rotation_sin, rotation_cos); }

glm::vec3 Eq3Brdf::eval(const glm::vec3& wo, const glm::vec3& wi) const {
    glm::vec3 out(0.0f);
    if (wi.z > 0.0f) out = safe_diffuse(*this) * kInvPi;
    float a, denom;
    const glm::vec3 num = specular_numerator(*this, wo, wi, a, denom);
    // f itself is unbounded at grazing angles; the floor keeps it finite (eval_cos needs no floor).
    out += num / std::max(denom, 1e-6f);
    return out;
}

glm::vec3 Eq3Brdf::eval_cos(const glm::vec3& wo, const glm::vec3& wi) const {
    glm::vec3 out(0.0f);
    if (wi.z > 0.0f) out = safe_diffuse(*this) * (kInvPi * std::min(wi.z, 1.0f));
    return out + specular_cos(wo, wi);
}

glm::vec3 Eq3Brdf::specular_cos(const glm::vec3& wo, const glm::vec3& wi) const {
    float a, denom;
    const glm::vec3 num = specular_numerator(*this, wo, wi, a, denom);
    if (num == glm::vec3(0.0f)) return num;
    return num * (a / denom);  // a / (a + b - ab) <= 1
}

std::optional<BrdfSample> Eq3Brdf::sample(const glm::vec3& wo, const glm::vec2& u, float u_lobe) const {
    const Mixture m = mixture(*this, wo);
    BrdfSample s;
    if (!(u_lobe >= 0.0f)) u_lobe = 0.0f;
    if (u_lobe < m.p_spec) {
        // Pick S_k by q_k with the remapped lobe number.
        float uk = u_lobe / m.p_spec;
        const int n = std::min(lobe_count, kMaxLobesPerPoint);
        int k = 0;
        for (; k < n - 1; ++k) {
            if (uk < m.q[size_t(k)]) break;
            uk -= m.q[size_t(k)];
        }
        while (k > 0 && !(m.q[size_t(k)] > 0.0f)) --k;  // rounding ran past the last non-empty lobe
        const SpecularMapTable* t = maps[size_t(k)];
        if (!t) return std::nullopt;
        float pdf_hp = 0.0f;
        const glm::vec3 hp = t->sample_half(u, pdf_hp);
        if (!(pdf_hp > 0.0f)) return std::nullopt;
        // Undo rotation and tilt: H' = (T(theta), phi + rotation) -> H = (theta, phi).
        const float sin_tp = std::sqrt(pos(hp.x * hp.x + hp.y * hp.y));
        const float cphp = sin_tp > 1e-7f ? hp.x / sin_tp : 1.0f;
        const float sphp = sin_tp > 1e-7f ? hp.y / sin_tp : 0.0f;
        float sin_t = sin_tp, cos_t = hp.z;
        if (tilt) {
            const float theta = tilt->invert(std::atan2(sin_tp, hp.z));
            if (theta < 0.0f) return std::nullopt;  // H' outside the curve's range: no H maps there
            sin_t = std::sin(theta), cos_t = std::cos(theta);
        }
        const float cr = rotation_cos, sr = rotation_sin;
        const glm::vec3 h(sin_t * (cphp * cr + sphp * sr), sin_t * (sphp * cr - cphp * sr), cos_t);
        const float wo_h = glm::dot(wo, h);
        if (!(wo_h > 0.0f)) return std::nullopt;
        s.wi = 2.0f * wo_h * h - wo;
        s.from_specular = true;
    } else {
        s.wi = sample_cosine_hemisphere(u);
    }
    const float l2 = glm::dot(s.wi, s.wi);
    if (!(l2 > 0.0f) || !std::isfinite(l2)) return std::nullopt;
    s.wi *= 1.0f / std::sqrt(l2);
    if (!(s.wi.z > 0.0f)) return std::nullopt;
    s.pdf = (1.0f - m.p_spec) * s.wi.z * kInvPi + (m.p_spec > 0.0f ? m.p_spec * specular_pdf(*this, m, wo, s.wi) : 0.0f);
    if (!(s.pdf > 0.0f) || !std::isfinite(s.pdf)) return std::nullopt;
    s.f_cos = eval_cos(wo, s.wi);
    return s;
}

float Eq3Brdf::specular_probability(const glm::vec3& wo) const {
    return mixture(*this, wo).p_spec;
}

float Eq3Brdf::pdf(const glm::vec3& wo, const glm::vec3& wi) const {
    if (!(wi.z > 0.0f)) return 0.0f;
    const Mixture m = mixture(*this, wo);
    float p = (1.0f - m.p_spec) * std::min(wi.z, 1.0f) * kInvPi;
    if (m.p_spec > 0.0f) p += m.p_spec * specular_pdf(*this, m, wo, wi);
    return std::isfinite(p) ? p : 0.0f;
}

glm::vec3 directional_albedo(const Eq3Brdf& f, const glm::vec3& wo, int n) {
    n = std::max(n, 1);
    glm::dvec3 sum(0.0);
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
            // Base-2 radical inverse of the sample number: stratifies the lobe choice across the grid.
            uint32_t b = uint32_t(j * n + i);
            b = (b << 16) | (b >> 16);
            b = ((b & 0x00ff00ffu) << 8) | ((b & 0xff00ff00u) >> 8);
            b = ((b & 0x0f0f0f0fu) << 4) | ((b & 0xf0f0f0f0u) >> 4);
            b = ((b & 0x33333333u) << 2) | ((b & 0xccccccccu) >> 2);
            b = ((b & 0x55555555u) << 1) | ((b & 0xaaaaaaaau) >> 1);
            const float ul = float(b) * 2.3283064365386963e-10f;
            const glm::vec2 u((float(i) + 0.5f) / float(n), (float(j) + 0.5f) / float(n));
            if (const auto s = f.sample(wo, u, ul)) sum += glm::dvec3(s->f_cos) / double(s->pdf);
        }
    return glm::vec3(sum / double(n * n));
}

}  // namespace matgraph::render
