// matgraph — render/preview/sheet.cpp: the specular design sheet and the shading every preview shares.
#include <algorithm>
#include <cmath>
#include <map>
#include <mutex>

#include <OpenImageIO/imagebufalgo.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "core/json_strict.h"
#include "core/math.h"
#include "core/read_file.h"
#include "render/parabolic.h"
#include "render/preview/preview.h"
#include "render/tilt.h"

namespace matgraph::render {

namespace {

// A label's coverage, rasterised by FreeType once per text and size. OIIO's render_text loads the face and
// rasterises on every call; the sheet's 36 labels that way cost more than shading all nine viewports.
struct LabelMask {
    int x0 = 0, y0 = 0, width = 0, height = 0;  // the box relative to the text's origin (baseline left)
    std::vector<float> coverage;
};

std::shared_ptr<const LabelMask> label_mask(const std::string& text, int font_size) {
    static std::mutex mu;
    static std::map<std::pair<std::string, int>, std::shared_ptr<const LabelMask>> cache;
    std::lock_guard<std::mutex> lk(mu);
    const auto key = std::make_pair(text, font_size);
    if (auto it = cache.find(key); it != cache.end()) return it->second;
    auto m = std::make_shared<LabelMask>();
    const OIIO::ROI box = OIIO::ImageBufAlgo::text_size(text, font_size, "DejaVuSans");
    if (box.defined() && box.width() > 0 && box.height() > 0) {
        OIIO::ImageBuf mask(OIIO::ImageSpec(box.width(), box.height(), 1, OIIO::TypeDesc::FLOAT));
        OIIO::ImageBufAlgo::zero(mask);
        const float white = 1.f;
        if (OIIO::ImageBufAlgo::render_text(mask, -box.xbegin, -box.ybegin, text, font_size, "DejaVuSans",
                                            OIIO::cspan<float>(&white, 1))) {
            m->x0 = box.xbegin, m->y0 = box.ybegin, m->width = box.width(), m->height = box.height();
            m->coverage.resize(size_t(m->width) * m->height);
            mask.get_pixels(mask.roi(), OIIO::TypeDesc::FLOAT, m->coverage.data());
        }
        (void)mask.geterror();
    }
    // No font: no labels, as before. Layouts are few; a bound keeps an odd caller from growing this forever.
    (void)OIIO::geterror();
    if (cache.size() >= 512) cache.clear();
    cache.emplace(key, m);
    return m;
}

// Draws `text` with its baseline's left end at (x, y) over an RGB float image, blending by coverage.
void draw_label(float* px, int width, int height, int x, int y, const std::string& text, int font_size,
                const glm::vec3& colour) {
    const auto m = label_mask(text, font_size);
    for (int j = 0; j < m->height; ++j) {
        const int py = y + m->y0 + j;
        if (py < 0 || py >= height) continue;
        for (int i = 0; i < m->width; ++i) {
            const int qx = x + m->x0 + i;
            const float a = m->coverage[size_t(j) * m->width + i];
            if (qx < 0 || qx >= width || a <= 0.f) continue;
            float* d = px + (size_t(py) * width + qx) * 3;
            for (int c = 0; c < 3; ++c) d[c] = d[c] * (1.f - a) + colour[c] * a;
        }
    }
}

glm::vec3 spherical(float theta, float phi) {
    return {std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi), std::cos(theta)};
}

// L and V symmetric about H, tilted by +-spread across the plane of N and H (so L.N == V.N > 0).
SheetViewport viewport_for_half(float theta_h_deg, float phi_h_deg, float spread_deg = 20.f) {
    const float th = theta_h_deg * kPi / 180.f, ph = phi_h_deg * kPi / 180.f, sp = spread_deg * kPi / 180.f;
    const glm::vec3 h = spherical(th, ph);
    const glm::vec3 p(-std::sin(ph), std::cos(ph), 0.f);  // horizontal, perpendicular to H's azimuth
    SheetViewport v;
    v.light = glm::normalize(std::cos(sp) * h + std::sin(sp) * p);
    v.view = glm::normalize(std::cos(sp) * h - std::sin(sp) * p);
    return v;
}

bool read_vec3(const nlohmann::json& j, const char* key, size_t idx, glm::vec3& out, std::string& error) {
    const std::string where = "layout: viewports[" + std::to_string(idx) + "]." + key;
    if (!j.contains(key)) return (error = where + " is missing"), false;
    const auto& a = j.at(key);
    if (!a.is_array() || a.size() != 3 || !a[0].is_number() || !a[1].is_number() || !a[2].is_number())
        return (error = where + " must be [x, y, z]"), false;
    glm::vec3 v(a[0].get<float>(), a[1].get<float>(), a[2].get<float>());
    const float len = glm::length(v);
    if (!std::isfinite(len) || len < 1e-6f) return (error = where + " has zero or non-finite length"), false;
    v /= len;
    if (v.z <= 0.f) return (error = where + " is not above the surface (z <= 0)"), false;
    out = v;
    return true;
}

bool read_int(const nlohmann::json& j, const char* key, int lo, int hi, int& out, std::string& error) {
    if (!j.contains(key)) return true;
    const auto& v = j.at(key);
    if (!v.is_number_integer() || v.get<long long>() < lo || v.get<long long>() > hi)
        return (error = std::string("layout: '") + key + "' must be an integer in [" + std::to_string(lo) + ", " +
                        std::to_string(hi) + "]"),
               false;
    out = v.get<int>();
    return true;
}

int grid_rows(const SheetLayout& l) { return (int(l.viewports.size()) + l.columns - 1) / std::max(1, l.columns); }
int grid_width(const SheetLayout& l) { return l.columns * l.viewport_size + (l.columns + 1) * l.gap; }
int grid_height(const SheetLayout& l) { return grid_rows(l) * l.viewport_size + (grid_rows(l) + 1) * l.gap; }
int discs_per_row(const SheetLayout& l) {
    return std::max(1, (grid_width(l) - l.gap) / (l.disc_size + l.gap));
}

inline void put(float* p, const glm::vec3& c) {
    p[0] = c.x;
    p[1] = c.y;
    p[2] = c.z;
}

}  // namespace

SheetLayout default_sheet_layout() {
    SheetLayout l;
    // Grid order (row-major, row 0 on top) matches where each half vector lands on the disc (v up).
    l.viewports = {viewport_for_half(55, 135), viewport_for_half(30, 90),  viewport_for_half(55, 45),
                   viewport_for_half(30, 180), viewport_for_half(0, 0),    viewport_for_half(30, 0),
                   viewport_for_half(55, 225), viewport_for_half(30, 270), viewport_for_half(55, 315)};
    return l;
}

nlohmann::json sheet_layout_to_json(const SheetLayout& l) {
    nlohmann::json vps = nlohmann::json::array();
    for (const auto& v : l.viewports)
        vps.push_back({{"light", {v.light.x, v.light.y, v.light.z}}, {"view", {v.view.x, v.view.y, v.view.z}}});
    return {{"columns", l.columns}, {"viewport_size", l.viewport_size}, {"disc_size", l.disc_size},
            {"gap", l.gap},         {"labels", l.labels},               {"viewports", vps}};
}

bool sheet_layout_from_json(const nlohmann::json& j, SheetLayout& out, std::string& error) {
    if (!j.is_object()) return (error = "layout: expected a JSON object"), false;
    SheetLayout l = default_sheet_layout();
    if (!read_int(j, "columns", 1, 64, l.columns, error) ||
        !read_int(j, "viewport_size", 8, 4096, l.viewport_size, error) ||
        !read_int(j, "disc_size", 8, 4096, l.disc_size, error) || !read_int(j, "gap", 0, 256, l.gap, error))
        return false;
    if (j.contains("labels")) {
        if (!j["labels"].is_boolean()) return (error = "layout: 'labels' must be true or false"), false;
        l.labels = j["labels"].get<bool>();
    }
    if (j.contains("viewports")) {
        const auto& a = j["viewports"];
        if (!a.is_array() || a.empty() || a.size() > 256)
            return (error = "layout: 'viewports' must be a list of 1 to 256 {light, view} objects"), false;
        l.viewports.clear();
        for (size_t i = 0; i < a.size(); ++i) {
            if (!a[i].is_object()) return (error = "layout: viewports[" + std::to_string(i) + "] is not an object"), false;
            SheetViewport v;
            if (!read_vec3(a[i], "light", i, v.light, error) || !read_vec3(a[i], "view", i, v.view, error))
                return false;
            l.viewports.push_back(v);
        }
    }
    out = l;
    return true;
}

bool read_sheet_layout(const std::filesystem::path& file, SheetLayout& out, std::string& error) {
    std::string text, why;
    if (!core::read_file_text(file, text, why)) return (error = "layout file " + why), false;
    nlohmann::json j;
    if (!core::parse_json_strict(text, j, why))  // a key given twice is an error, not its last value
        return (error = "layout file '" + file.string() + "': not valid JSON: " + why), false;
    if (!sheet_layout_from_json(j, out, error)) return (error = "'" + file.string() + "': " + error), false;
    return true;
}

glm::ivec2 sheet_viewport_origin(const SheetLayout& l, int k) {
    return {l.gap + (k % l.columns) * (l.viewport_size + l.gap), l.gap + (k / l.columns) * (l.viewport_size + l.gap)};
}

glm::ivec2 sheet_disc_origin(const SheetLayout& l, int k) {
    const int per = discs_per_row(l);
    return {l.gap + (k % per) * (l.disc_size + l.gap), grid_height(l) + (k / per) * (l.disc_size + l.gap)};
}

glm::ivec2 sheet_size(const SheetLayout& l, int spec_maps) {
    const int per = discs_per_row(l);
    const int rows = (spec_maps + per - 1) / per;
    return {std::max(grid_width(l), per * (l.disc_size + l.gap) + l.gap),
            grid_height(l) + rows * (l.disc_size + l.gap)};
}

glm::vec2 viewport_half_vector_disc(const ShadingMaterial& sm, const SheetViewport& vp) {
    const glm::vec3 h = glm::normalize(vp.light + vp.view);
    if (const TiltLut* tilt = sm.tilt(); tilt && !tilt->identity()) {
        const float theta = std::acos(std::clamp(h.z, -1.f, 1.f));
        const float phi = std::atan2(h.y, h.x);
        return direction_to_disc(spherical(tilt->apply(theta), phi));
    }
    return direction_to_disc(h);
}

glm::vec3 shade_point(const ShadingMaterial& sm, const HeightField& hf, glm::vec2 t, const glm::vec3& v_ts,
                      const glm::vec3& l_ts, const PreviewOptions& o) {
    // A light below the geometric surface lights nothing, whatever the perturbed normal says.
    if (l_ts.z <= 0.f || v_ts.z <= 0.f) return glm::vec3(0.f);
    const ParallaxHit hit = parallax_march(hf, t, v_ts, o.meso, o.forced_layers);
    const glm::vec2 uv = hit.t / hf.tiling;
    const SurfacePoint sp = sm.surface_at(uv);
    const Eq3Brdf& brdf = sp.brdf;
    glm::vec3 wo = v_ts, wi = l_ts;
    if (o.meso.mode != MesoMode::flat) {
        const glm::vec3& n = sp.normal;
        // SPEC section 4: T' = normalize(T - (T.N')N'), B' = N' x T', with T = +u.
        const glm::vec3 tp = glm::normalize(glm::vec3(1.f, 0.f, 0.f) - n.x * n);
        const glm::vec3 bp = glm::cross(n, tp);
        wo = {glm::dot(v_ts, tp), glm::dot(v_ts, bp), glm::dot(v_ts, n)};
        wi = {glm::dot(l_ts, tp), glm::dot(l_ts, bp), glm::dot(l_ts, n)};
    }
    glm::vec3 c = brdf.eval_cos(wo, wi) * o.light_intensity;
    if (moves_surface(o.meso.mode)) c *= parallax_shadow(hf, hit, l_ts, o.meso, o.forced_layers);
    return c;
}

void render_patch(const ShadingMaterial& sm, const SheetViewport& vp, int n, const PreviewOptions& o,
                  const HeightField& hf, float* rgb, size_t row_stride) {
    tbb::parallel_for(tbb::blocked_range<int>(0, n, 4), [&](const tbb::blocked_range<int>& r) {
        ShadeBatch batch;
        batch.resize(size_t(n));
        for (int j = r.begin(); j < r.end(); ++j) {
            for (int i = 0; i < n; ++i) batch.set(size_t(i), viewport_pixel_uv(i, j, n) * hf.tiling, vp.view, vp.light);
            shade_points(sm, hf, batch, size_t(n), o, rgb + size_t(j) * row_stride);
        }
    });
}

bool render_patch(const ShadingMaterial& sm, const SheetViewport& vp, int n, const PreviewOptions& o,
                  OIIO::ImageBuf& out, std::string& error) {
    if (n < 1 || n > 16384) return (error = "render_patch: size must be in [1, 16384]"), false;
    out.reset(OIIO::ImageSpec(n, n, 3, OIIO::TypeDesc::FLOAT));
    render_patch(sm, vp, n, o, *shared_height_field(sm), static_cast<float*>(out.localpixels()), size_t(n) * 3);
    return true;
}

bool render_design_sheet(const ShadingMaterial& sm, const SheetLayout& layout, OIIO::ImageBuf& out,
                         std::string& error, const PreviewOptions& o) {
    if (layout.viewports.empty()) return (error = "design sheet: the layout has no viewports"), false;
    if (layout.columns < 1 || layout.viewport_size < 1 || layout.disc_size < 1 || layout.gap < 0)
        return (error = "design sheet: layout sizes must be positive"), false;
    for (size_t k = 0; k < layout.viewports.size(); ++k) {
        const auto& v = layout.viewports[k];
        if (!(v.light.z > 0.f) || !(v.view.z > 0.f) || std::abs(glm::length(v.light) - 1.f) > 1e-3f ||
            std::abs(glm::length(v.view) - 1.f) > 1e-3f)
            return (error = "design sheet: viewport " + std::to_string(k) +
                            " needs unit light and view directions above the surface"),
                   false;
    }
    const auto& tables = sm.specular_tables();
    const int nspec = int(tables.size());
    const glm::ivec2 size = sheet_size(layout, nspec);
    const OIIO::ImageSpec& have = out.spec();
    if (!out.initialized() || have.width != size.x || have.height != size.y || have.nchannels != 3 ||
        have.format != OIIO::TypeDesc::FLOAT || !out.localpixels())
        out.reset(OIIO::ImageSpec(size.x, size.y, 3, OIIO::TypeDesc::FLOAT));
    float* px = static_cast<float*>(out.localpixels());
    const size_t stride = size_t(size.x) * 3;

    const auto hf_shared = shared_height_field(sm);
    const HeightField& hf = *hf_shared;
    const int nvp = int(layout.viewports.size()), vs = layout.viewport_size, ds = layout.disc_size;
    // One flat list of rows over every block keeps both cores busy until the end of the frame.
    const int vp_rows = nvp * vs, total_rows = vp_rows + nspec * ds;
    const glm::vec3 rim(0.3f), outside = o.background * 2.f;
    tbb::parallel_for(tbb::blocked_range<int>(0, size.y, 16), [&](const tbb::blocked_range<int>& r) {
        for (int y = r.begin(); y < r.end(); ++y)
            for (int x = 0; x < size.x; ++x) put(px + y * stride + 3 * x, o.background);
    });
    // The discs depend on the specular maps only, which a rebuild shares when they did not change.
    std::vector<std::shared_ptr<const std::vector<float>>> discs;
    for (const auto& t : tables) discs.push_back(t->disc_image(ds));
    tbb::parallel_for(tbb::blocked_range<int>(0, total_rows, 2), [&](const tbb::blocked_range<int>& r) {
        ShadeBatch batch;
        batch.resize(size_t(vs));
        for (int row = r.begin(); row < r.end(); ++row) {
            if (row < vp_rows) {
                const int k = row / vs, j = row % vs;
                const SheetViewport& vp = layout.viewports[k];
                const glm::ivec2 org = sheet_viewport_origin(layout, k);
                float* dst = px + size_t(org.y + j) * stride + size_t(org.x) * 3;
                for (int i = 0; i < vs; ++i)
                    batch.set(size_t(i), viewport_pixel_uv(i, j, vs) * hf.tiling, vp.view, vp.light);
                shade_points(sm, hf, batch, size_t(vs), o, dst);
            } else {
                const int k = (row - vp_rows) / ds, j = (row - vp_rows) % ds;
                const glm::ivec2 org = sheet_disc_origin(layout, k);
                float* dst = px + size_t(org.y + j) * stride + size_t(org.x) * 3;
                const float b = 1.f - (float(j) + 0.5f) / float(ds);
                for (int i = 0; i < ds; ++i) {
                    const glm::vec2 st = ab_to_disc({(float(i) + 0.5f) / float(ds), b});
                    const float rr = std::sqrt(glm::dot(st, st));
                    if (std::abs(rr - 1.f) < 1.5f / float(ds)) put(dst + 3 * i, rim);
                    else if (rr > 1.f) put(dst + 3 * i, outside);
                    else std::copy_n(&(*discs[size_t(k)])[(size_t(j) * size_t(ds) + size_t(i)) * 3], 3, dst + 3 * i);
                }
            }
        }
    });
    // Red dots where each viewport's half vector lands, with a dark ring so they read on white maps too.
    const float dot_r = std::max(2.f, float(ds) / 40.f);
    const glm::vec3 label_colour(1.f, 1.f, 0.3f);
    for (int k = 0; k < nspec; ++k) {
        const glm::ivec2 org = sheet_disc_origin(layout, k);
        for (int v = 0; v < nvp; ++v) {
            const glm::vec2 st = viewport_half_vector_disc(sm, layout.viewports[v]);
            const float cx = float(org.x) + (st.x + 1.f) * 0.5f * float(ds);
            const float cy = float(org.y) + (1.f - (st.y + 1.f) * 0.5f) * float(ds);
            const int r = int(std::ceil(dot_r + 1.5f));
            for (int y = int(cy) - r; y <= int(cy) + r; ++y)
                for (int x = int(cx) - r; x <= int(cx) + r; ++x) {
                    if (x < org.x || y < org.y || x >= org.x + ds || y >= org.y + ds) continue;
                    const float d = std::hypot(float(x) + 0.5f - cx, float(y) + 0.5f - cy);
                    if (d <= dot_r) put(px + y * stride + 3 * x, {1.f, 0.f, 0.f});
                    else if (d <= dot_r + 1.2f) put(px + y * stride + 3 * x, {0.f, 0.f, 0.f});
                }
            if (layout.labels)
                draw_label(px, size.x, size.y, int(cx + dot_r + 2), int(cy + dot_r), std::to_string(v + 1),
                           std::max(9, ds / 14), label_colour);
        }
    }
    if (layout.labels)
        for (int v = 0; v < nvp; ++v) {
            const glm::ivec2 org = sheet_viewport_origin(layout, v);
            draw_label(px, size.x, size.y, org.x + 4, org.y + std::max(10, vs / 11), std::to_string(v + 1),
                       std::max(9, vs / 12), label_colour);
        }
    return true;
}

}  // namespace matgraph::render
