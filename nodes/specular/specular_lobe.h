// matgraph — nodes/specular/specular_lobe.h
// Generated specular colour maps S_k (SPEC section 7, step 7) as parabolic maps (SPEC section 5): a pixel
// (i, j) of an N x N map is the disc point s = 2(i+0.5)/N - 1, t = 1 - 2(j+0.5)/N (b up like v, row 0 on
// top); its half-vector inclination is theta = 2 atan(|(s,t)|) and its azimuth phi = atan2(t, s).
#pragma once

#include <array>
#include <string>
#include <utility>
#include <vector>

#include <OpenImageIO/imagebuf.h>

namespace matgraph::nodes {

/// The lobe shapes. Every width is a half width at half maximum, in degrees of the half vector: the lobe is
/// exp(-ln2 (distance/width)^2), so it is 0.5 * peak at `width` from its centre line.
enum class LobeShape {
    dot,         ///< a glossy dot at the disc centre (theta = 0): distance = theta
    ellipse,     ///< anisotropic dot: distances theta cos(phi - angle) / width_x and theta sin(phi - angle) /
                 ///< width_y
    ring,        ///< a ring (belt) at inclination theta_ring: distance = |theta - theta_ring|
    color_belt,  ///< a ring whose colour is the hue wheel of its azimuth (the paper's Fig. 13)
};
/// The spellings of LobeShape in graph files (node declarations take them from here).
inline const std::vector<std::pair<std::string, LobeShape>> kLobeShapeNames = {
    {"dot", LobeShape::dot},
    {"ellipse", LobeShape::ellipse},
    {"ring", LobeShape::ring},
    {"color_belt", LobeShape::color_belt}};

/// How a painted map combines with the generated lobe.
enum class PaintMode { add, multiply };
inline const std::vector<std::pair<std::string, PaintMode>> kPaintModeNames = {
    {"add", PaintMode::add}, {"multiply", PaintMode::multiply}};

/// Parameters of specular_lobe.
struct LobeOptions {
    int size = 128;  ///< map width and height, 2..4096
    LobeShape shape = LobeShape::dot;
    std::array<float, 3> color{1.f, 1.f, 1.f};  ///< linear RGB (color_belt: multiplies the hue wheel)
    float intensity = 1.f;                      ///< peak value scale, >= 0
    float width_deg = 10.f;                     ///< dot, ring, color_belt
    float width_x_deg = 20.f;                   ///< ellipse, along the direction `angle_deg`
    float width_y_deg = 5.f;                    ///< ellipse, across it
    float angle_deg = 0.f;                      ///< ellipse orientation, from +s towards +t
    float theta_deg = 45.f;                     ///< ring / color_belt inclination, 0..90
    bool partial = false;        ///< ring / color_belt: only the azimuths from belt_start to belt_end
    float belt_start_deg = 0.f;  ///< counter-clockwise from +s
    float belt_end_deg = 180.f;
    float belt_soft_deg = 5.f;   ///< smooth fade inside each end of a partial belt (0 = hard)
    float hue_offset_deg = 0.f;  ///< color_belt: hue at azimuth 0
};

/// Generates an RGB float parabolic map. Texels outside the unit disc are 0. With `paint` (RGB or 1-channel
/// grey; any size, resized to `size` when it differs) the painted map is added to or multiplies the lobe
/// inside the disc. False with a message on bad options or a NaN/Inf paint pixel.
bool specular_lobe(const LobeOptions& options, const OIIO::ImageBuf* paint, PaintMode mode,
                   OIIO::ImageBuf& out, std::string& error);

/// Marks the parabolic disc on an image in place (for tools and previews): the rim (theta = 90 degrees) and
/// optional circles at the inclinations `rings_deg` (at radius tan(theta/2)), `thickness_px` pixels wide, in
/// `color` (channels past the image's count are dropped; a 1-channel image gets the colour's mean).
bool draw_disc_outline(OIIO::ImageBuf& image, const std::array<float, 3>& color, float thickness_px,
                       const std::vector<float>& rings_deg, std::string& error);

}  // namespace matgraph::nodes
