// matgraph — render/parabolic.h
// Heidrich–Seidel parabolic mapping of the upper hemisphere onto the unit disc (SPEC section 5).
#pragma once

#include <cmath>

#include <glm/glm.hpp>

namespace matgraph::render {

/// Direction (unit, z >= 0 in the local frame) -> disc point (s, t), |(s,t)| <= 1. Centre = +z.
inline glm::vec2 direction_to_disc(const glm::vec3& d) {
    const float z = std::max(d.z, 0.0f);
    return glm::vec2(d.x, d.y) / (1.0f + z);
}

/// Disc point -> unit direction on the upper hemisphere.
inline glm::vec3 disc_to_direction(const glm::vec2& st) {
    const float r2 = glm::dot(st, st);
    return glm::vec3(2.0f * st.x, 2.0f * st.y, 1.0f - r2) / (1.0f + r2);
}

/// Texture coordinates (a, b) in [0,1]^2 of a disc point; b points up like v.
inline glm::vec2 disc_to_ab(const glm::vec2& st) { return (st + 1.0f) * 0.5f; }
inline glm::vec2 ab_to_disc(const glm::vec2& ab) { return ab * 2.0f - 1.0f; }

/// Solid angle per unit disc area: d(omega) = 4 / (1 + r^2)^2 ds dt.
inline float disc_jacobian_st(const glm::vec2& st) {
    const float q = 1.0f + glm::dot(st, st);
    return 4.0f / (q * q);
}
/// Solid angle per unit (a, b) area: d(omega) = 16 / (1 + r^2)^2 da db.
inline float disc_jacobian_ab(const glm::vec2& st) { return 4.0f * disc_jacobian_st(st); }

}  // namespace matgraph::render
