// matgraph — render/material.cpp: Map helpers and Material::validate. Folder I/O is in material_io.cpp.
#include "render/material.h"

#include "core/finite.h"

#include <algorithm>
#include <cmath>

#include <tbb/blocked_range.h>
#include <tbb/parallel_reduce.h>

namespace matgraph::render {

int Map::channels() const {
    if (image) return image->spec().nchannels;
    return int(constant.size());
}

size_t count_non_finite(const OIIO::ImageBuf& img) {
    const auto& spec = img.spec();
    const size_t row_values = size_t(spec.width) * spec.nchannels;
    if (row_values == 0 || spec.height <= 0) return 0;
    const bool in_place = spec.format == OIIO::TypeDesc::FLOAT && img.localpixels() &&
                          img.pixel_stride() == OIIO::stride_t(spec.nchannels * sizeof(float)) &&
                          img.scanline_stride() == OIIO::stride_t(row_values * sizeof(float));
    const float* base = in_place ? static_cast<const float*>(img.localpixels()) : nullptr;
    // An integer count summed per block: the total is the same whatever the split.
    return tbb::parallel_reduce(
        tbb::blocked_range<int>(0, spec.height), size_t(0),
        [&](const tbb::blocked_range<int>& rows, size_t bad) {
            std::vector<float> row;
            for (int y = rows.begin(); y != rows.end(); ++y) {
                const float* p = base ? base + size_t(y) * row_values : nullptr;
                if (!p) {
                    row.resize(row_values);
                    img.get_pixels(OIIO::ROI(spec.x, spec.x + spec.width, spec.y + y, spec.y + y + 1, 0, 1, 0,
                                             spec.nchannels),
                                   OIIO::TypeDesc::FLOAT, row.data());
                    p = row.data();
                }
                bad += matgraph::count_non_finite(p, row_values);
            }
            return bad;
        },
        [](size_t a, size_t b) { return a + b; });
}

namespace {

std::string size_text(const OIIO::ImageSpec& s) { return std::to_string(s.width) + "x" + std::to_string(s.height); }

// Shape and finiteness of one map; `required` channels (0 = any but at least one).
// Images known finite: those a previously validated material holds (immutable, shared_ptr<const>).
using KnownFinite = std::vector<const OIIO::ImageBuf*>;

void check_map(const Map& m, const std::string& name, int required, const KnownFinite& known,
               std::vector<std::string>& out) {
    if (m.image) {
        const auto& spec = m.image->spec();
        if (spec.width <= 0 || spec.height <= 0 || spec.nchannels <= 0) {
            out.push_back("map '" + name + "': image is empty");
            return;
        }
        if (required > 0 && spec.nchannels != required)
            out.push_back("map '" + name + "': expected " + std::to_string(required) + " channel(s), got " +
                          std::to_string(spec.nchannels));
        const bool skip = std::find(known.begin(), known.end(), m.image.get()) != known.end();
        const size_t bad = skip ? 0 : count_non_finite(*m.image);
        if (bad) out.push_back("map '" + name + "': " + std::to_string(bad) + " NaN/Inf value(s)");
    } else {
        if (m.constant.empty()) {
            out.push_back("map '" + name + "': neither an image nor a constant");
            return;
        }
        if (required > 0 && int(m.constant.size()) != required)
            out.push_back("map '" + name + "': constant has " + std::to_string(m.constant.size()) +
                          " value(s), expected " + std::to_string(required));
        for (float v : m.constant)
            if (!std::isfinite(v)) {
                out.push_back("map '" + name + "': constant is NaN/Inf");
                break;
            }
    }
}

}  // namespace

std::vector<std::string> Material::validate(const Material* validated) const {
    // Skip the NaN scan of images shared with a material that passed validation (a one-map edit rescans one).
    KnownFinite known;
    if (validated) {
        for (const Map* m : {&validated->height, &validated->diffuse, &validated->specular_mask, &validated->fresnel,
                             &validated->index, &validated->rotation})
            if (m->image) known.push_back(m->image.get());
        for (const Map& m : validated->specular_maps)
            if (m.image) known.push_back(m.image.get());
    }
    std::vector<std::string> out;
    const int K = int(specular_maps.size());
    if (K == 0) out.push_back("no specular colour map (at least one is required)");
    if (K > kMaxSpecularMaps)
        out.push_back(std::to_string(K) + " specular colour maps (at most " + std::to_string(kMaxSpecularMaps) + ")");

    check_map(height, "height", 1, known, out);
    check_map(diffuse, "diffuse", 3, known, out);
    check_map(specular_mask, "specular_mask", 1, known, out);
    check_map(fresnel, "fresnel", 1, known, out);
    check_map(rotation, "rotation", 1, known, out);
    const bool has_index = index.image || !index.constant.empty();
    if (has_index) {
        check_map(index, "index", 0, known, out);
        if (index.channels() != K)
            out.push_back("map 'index': " + std::to_string(index.channels()) + " channel(s) but " +
                          std::to_string(K) + " specular colour map(s)");
    } else if (K > 1) {
        out.push_back("map 'index': missing, but there are " + std::to_string(K) + " specular colour maps");
    }
    for (int k = 0; k < K; ++k) check_map(specular_maps[size_t(k)], "specular_" + std::to_string(k), 3, known, out);

    // The spatial maps are sampled with the same texel grid; constants fit any size.
    const std::pair<const Map*, const char*> spatial[] = {{&height, "height"},          {&diffuse, "diffuse"},
                                                          {&specular_mask, "specular_mask"}, {&fresnel, "fresnel"},
                                                          {&index, "index"},            {&rotation, "rotation"}};
    const Map* ref = nullptr;
    const char* ref_name = nullptr;
    for (const auto& [m, name] : spatial) {
        if (!m->image) continue;
        const auto& s = m->image->spec();
        if (!ref) {
            ref = m, ref_name = name;
        } else if (s.width != ref->image->spec().width || s.height != ref->image->spec().height) {
            out.push_back(std::string("map '") + name + "' is " + size_text(s) + " but '" + ref_name + "' is " +
                          size_text(ref->image->spec()) + " (spatial maps must share one size)");
        }
    }

    if (tilt.points.size() < 2) out.push_back("tilt: needs at least 2 control points");
    for (size_t i = 0; i < tilt.points.size(); ++i) {
        const auto& [x, y] = tilt.points[i];
        if (!std::isfinite(x) || !std::isfinite(y) || x < 0.f || x > 1.f || y < 0.f || y > 1.f) {
            out.push_back("tilt: control point " + std::to_string(i) + " is outside [0,1] x [0,1]");
            break;
        }
        if (i > 0 && !(x > tilt.points[i - 1].first)) {
            out.push_back("tilt: control point x values must increase (point " + std::to_string(i) + ")");
            break;
        }
    }
    if (!std::isfinite(depth) || depth < 0.f) out.push_back("depth must be finite and >= 0");
    if (!std::isfinite(specular_scale) || specular_scale < 0.f)
        out.push_back("specular_scale must be finite and >= 0");
    if (!std::isfinite(tiling_u) || !std::isfinite(tiling_v) || tiling_u <= 0.f || tiling_v <= 0.f)
        out.push_back("tiling must be finite and > 0");
    return out;
}

}  // namespace matgraph::render
