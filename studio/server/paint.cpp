// matgraph — studio/server/paint.cpp
#include "core/color.h"
#include "studio/server/paint.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <fstream>

#include <OpenImageIO/imageio.h>

#include "render/material.h"

namespace matgraph::studio {
namespace fs = std::filesystem;

namespace {

bool read_number(const nlohmann::json& j, const char* key, float lo, float hi, float& out, std::string& error) {
    if (!j.contains(key)) return true;
    const auto& v = j[key];
    if (!v.is_number() || !std::isfinite(v.get<double>()) || v.get<double>() < lo || v.get<double>() > hi)
        return (error = std::string("paint: '") + key + "' must be a number in [" + std::to_string(lo) + ", " +
                        std::to_string(hi) + "]"),
               false;
    out = v.get<float>();
    return true;
}

bool read_color(const nlohmann::json& v, glm::vec3& out, std::string& error) {
    glm::vec3 srgb;
    if (v.is_string()) {
        const std::string s = v.get<std::string>();
        unsigned r = 0, g = 0, b = 0;
        if (s.size() != 7 || s[0] != '#' || std::sscanf(s.c_str() + 1, "%2x%2x%2x", &r, &g, &b) != 3)
            return (error = "paint: 'color' must be \"#rrggbb\" or [r, g, b], got '" + s + "'"), false;
        srgb = {r / 255.f, g / 255.f, b / 255.f};
    } else if (v.is_array() && v.size() == 3 && std::all_of(v.begin(), v.end(), [](const auto& x) {
                   return x.is_number() && x.template get<double>() >= 0 && x.template get<double>() <= 1;
               })) {
        srgb = {v[0].get<float>(), v[1].get<float>(), v[2].get<float>()};
    } else {
        return (error = "paint: 'color' must be \"#rrggbb\" or [r, g, b] with values in [0, 1]"), false;
    }
    out = {matgraph::srgb_decode(srgb.r), matgraph::srgb_decode(srgb.g), matgraph::srgb_decode(srgb.b)};
    return true;
}

float distance_to_segment(glm::vec2 p, glm::vec2 a, glm::vec2 b) {
    const glm::vec2 ab = b - a;
    const float len2 = glm::dot(ab, ab);
    const float t = len2 > 0 ? std::clamp(glm::dot(p - a, ab) / len2, 0.f, 1.f) : 0.f;
    return glm::length(p - (a + t * ab));
}

}  // namespace

bool paint_stroke_from_json(const nlohmann::json& j, PaintStroke& out, std::string& error) {
    if (!j.is_object()) return (error = "paint: expected a JSON object"), false;
    PaintStroke s;
    if (!j.contains("map") || !j["map"].is_number_integer() || j["map"].get<int>() < 0 ||
        j["map"].get<int>() >= render::kMaxSpecularMaps)
        return (error = "paint: 'map' must be a specular map index"), false;
    s.map = j["map"].get<int>();
    if (!j.contains("points") || !j["points"].is_array() || j["points"].empty())
        return (error = "paint: 'points' must be a non-empty list of [x, y]"), false;
    for (const auto& p : j["points"]) {
        if (!p.is_array() || p.size() != 2 || !p[0].is_number() || !p[1].is_number())
            return (error = "paint: each point must be [x, y]"), false;
        const glm::vec2 v{p[0].get<float>(), p[1].get<float>()};
        if (!std::isfinite(v.x) || !std::isfinite(v.y) || v.x < -1 || v.x > 2 || v.y < -1 || v.y > 2)
            return (error = "paint: point coordinates must be fractions of the map in [0, 1]"), false;
        s.points.push_back(v);
    }
    if (j.contains("color") && !read_color(j["color"], s.color, error)) return false;
    if (!read_number(j, "radius", 1e-4f, 0.5f, s.radius, error) ||
        !read_number(j, "opacity", 0.f, 1.f, s.opacity, error))
        return false;
    if (j.contains("erase")) {
        if (!j["erase"].is_boolean()) return (error = "paint: 'erase' must be true or false"), false;
        s.erase = j["erase"].get<bool>();
    }
    out = std::move(s);
    return true;
}

size_t paint_stroke(OIIO::ImageBuf& img, const PaintStroke& s) {
    const OIIO::ImageSpec& spec = img.spec();
    if (s.points.empty() || spec.nchannels < 3 || spec.format != OIIO::TypeDesc::FLOAT || !img.localpixels())
        return 0;
    const int w = spec.width, h = spec.height, nc = spec.nchannels;
    const glm::vec3 target = s.erase ? glm::vec3(0.f) : s.color;
    const float r = s.radius * float(w);  // pixels
    glm::vec2 lo(1e9f), hi(-1e9f);
    std::vector<glm::vec2> pts;
    for (const auto& p : s.points) {
        pts.push_back({p.x * float(w), p.y * float(h)});
        lo = glm::min(lo, pts.back());
        hi = glm::max(hi, pts.back());
    }
    const int x0 = std::max(0, int(std::floor(lo.x - r))), x1 = std::min(w - 1, int(std::ceil(hi.x + r)));
    const int y0 = std::max(0, int(std::floor(lo.y - r))), y1 = std::min(h - 1, int(std::ceil(hi.y + r)));
    float* px = static_cast<float*>(img.localpixels());
    size_t changed = 0;
    for (int y = y0; y <= y1; ++y)
        for (int x = x0; x <= x1; ++x) {
            const glm::vec2 c{float(x) + 0.5f, float(y) + 0.5f};
            float d = glm::length(c - pts[0]);
            for (size_t i = 1; i < pts.size(); ++i) d = std::min(d, distance_to_segment(c, pts[i - 1], pts[i]));
            if (d > r) continue;
            float* p = px + (size_t(y) * size_t(w) + size_t(x)) * size_t(nc);
            for (int k = 0; k < 3; ++k) p[k] += (target[k] - p[k]) * s.opacity;
            ++changed;
        }
    return changed;
}

bool write_map_atomically(const OIIO::ImageBuf& linear, const fs::path& file, const std::string& encoding,
                          std::string& error) {
    const OIIO::ImageSpec& s = linear.spec();
    if (s.nchannels < 3) return (error = "'" + file.string() + "': a colour map needs 3 channels"), false;
    std::vector<float> px(size_t(s.width) * s.height * 3);
    linear.get_pixels(OIIO::ROI(0, s.width, 0, s.height, 0, 1, 0, 3), OIIO::TypeDesc::FLOAT, px.data());
    const bool srgb = encoding == "srgb";
    for (float& v : px) v = std::clamp(srgb ? matgraph::srgb_encode(v) : v, 0.f, 1.f);
    std::string ext = file.extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    // The temporary keeps the extension (the writer picks its format from it) and starts with a dot.
    const fs::path tmp = file.parent_path() / ("." + file.stem().string() + ".studio-" + std::to_string(::getpid()) + ext);
    OIIO::ImageSpec out_spec(s.width, s.height, 3, ext == ".exr" ? OIIO::TypeDesc::HALF : OIIO::TypeDesc::UINT16);
    if (ext == ".png" && srgb) out_spec.attribute("oiio:ColorSpace", "sRGB");
    auto out = OIIO::ImageOutput::create(tmp.string());
    if (!out || !out->open(tmp.string(), out_spec) || !out->write_image(OIIO::TypeDesc::FLOAT, px.data()) ||
        !out->close()) {
        error = "cannot write '" + tmp.string() + "': " + (out ? out->geterror() : OIIO::geterror());
        std::error_code ec;
        fs::remove(tmp, ec);
        return false;
    }
    std::error_code ec;
    fs::rename(tmp, file, ec);
    if (ec) {
        fs::remove(tmp, ec);
        return (error = "cannot replace '" + file.string() + "': " + ec.message()), false;
    }
    return true;
}

}  // namespace matgraph::studio
