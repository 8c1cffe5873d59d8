// matgraph — studio/server/paint.h
// The studio's brush: strokes on a specular colour map, and writing one map file back atomically.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <OpenImageIO/imagebuf.h>
#include <glm/glm.hpp>
#include <nlohmann/json.hpp>

namespace matgraph::studio {

/// One brush stroke. Positions are fractions of the map (x right, y down, [0, 1]), as the page's view of
/// the disc gives them; the radius is a fraction of the map's width.
struct PaintStroke {
    int map = 0;                          ///< specular map index
    std::vector<glm::vec2> points;        ///< at least one
    glm::vec3 color{1.f, 1.f, 1.f};       ///< linear RGB
    float radius = 0.02f;                 ///< (0, 0.5]
    float opacity = 1.f;                  ///< [0, 1]
    bool erase = false;                   ///< paints black (no reflection) instead of `color`
};

/// Parses {"map": k, "points": [[x, y], ...], "color": [r, g, b] (sRGB 0..1) or "#rrggbb", "radius",
/// "opacity", "erase"}. False with a message naming the field.
bool paint_stroke_from_json(const nlohmann::json& j, PaintStroke& out, std::string& error);

/// Paints the stroke into `img` (float RGB, linear): every pixel within `radius` of the polyline moves
/// towards the colour by `opacity` (once per stroke, however many segments cover it). Returns the number
/// of pixels changed.
size_t paint_stroke(OIIO::ImageBuf& img, const PaintStroke& s);

/// Writes a colour map (linear RGB float) to `file` with the encoding material.json names ("srgb" or
/// "linear"), 16-bit for PNG: into a temporary file beside it, then renamed over it, so a reader (the
/// folder watch, a paint program) never sees a half-written map. False with a message naming the file.
bool write_map_atomically(const OIIO::ImageBuf& linear, const std::filesystem::path& file,
                          const std::string& encoding, std::string& error);

}  // namespace matgraph::studio
