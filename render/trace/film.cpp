// matgraph — render/trace/film.cpp
#include "render/trace/film.h"

#include <algorithm>
#include <cmath>

#include <OpenImageIO/imageio.h>

#include "render/image_file.h"

namespace matgraph::render::trace {

namespace {
float srgb_encode(float x) {
    x = std::clamp(std::isfinite(x) ? x : 0.f, 0.f, 1.f);
    return x <= 0.0031308f ? 12.92f * x : 1.055f * std::pow(x, 1.f / 2.4f) - 0.055f;
}

void add_metadata(OIIO::ImageSpec& spec, const RenderResult& r) {
    spec.attribute("matgraph:spp", r.max_spp);
    spec.attribute("matgraph:seconds", float(r.seconds));
    spec.attribute("matgraph:build_seconds", float(r.build_seconds));
    spec.attribute("matgraph:seed", int(r.seed));
    spec.attribute("matgraph:samples", std::to_string(r.samples));
    spec.attribute("matgraph:rays", std::to_string(r.rays));
    spec.attribute("matgraph:rejected_samples", std::to_string(r.rejected));
    spec.attribute("matgraph:strategy", r.strategy);
    spec.attribute("matgraph:stopped_early", int(r.stopped_early));
    if (!r.objects.empty()) {
        std::string objects;  // one line per object: what its height map became
        for (const ObjectGeometry& g : r.objects) {
            if (!objects.empty()) objects += '\n';
            objects += describe(g);
        }
        spec.attribute("matgraph:objects", objects);
    }
    spec.attribute("Software", "matgraph");
    // Where the image lies in the full render (the EXR data and display windows) and which samples it holds.
    spec.x = r.x;
    spec.y = r.y;
    spec.full_x = 0;
    spec.full_y = 0;
    spec.full_width = r.full_width > 0 ? r.full_width : r.width;
    spec.full_height = r.full_height > 0 ? r.full_height : r.height;
    spec.attribute("matgraph:sample_first", r.sample_first);
    spec.attribute("matgraph:sample_count", r.sample_count > 0 ? r.sample_count : r.max_spp);
    spec.attribute("matgraph:spp_total", r.spp_total > 0 ? r.spp_total : r.max_spp);
    spec.attribute("matgraph:adaptive", int(r.adaptive));
    if (!r.render_key.empty()) spec.attribute("matgraph:render_key", r.render_key);
}

const char* kSumNames[kSumQuantities] = {"R",   "G",   "B", "albedo.R", "albedo.G", "albedo.B", "N.X",
                                         "N.Y", "N.Z", "Z", "lum",      "lum2",     "rgb2"};
}  // namespace

bool write_exr(const RenderResult& r, const std::filesystem::path& file, std::string& error) {
    if (r.width <= 0 || r.height <= 0) {
        error = "cannot write '" + file.string() + "': empty image";
        return false;
    }
    const size_t n = size_t(r.width) * r.height;
    const bool with_sums = r.sums.count.size() == n && n > 0;
    const int nc = 12 + (with_sums ? kSumQuantities * kFixedPieces : 0);
    OIIO::ImageSpec spec(r.width, r.height, nc, OIIO::TypeDesc::FLOAT);
    spec.channelnames = {"R", "G", "B", "albedo.R", "albedo.G", "albedo.B", "N.X", "N.Y", "N.Z", "Z", "spp", "variance"};
    if (with_sums)
        for (int q = 0; q < kSumQuantities; ++q)
            for (int i = 0; i < kFixedPieces; ++i) spec.channelnames.push_back(sum_channel_name(q, i));
    spec.alpha_channel = -1;
    spec.z_channel = 9;
    spec.attribute("compression", "zip");
    add_metadata(spec, r);
    if (with_sums) spec.attribute("matgraph:part", 1);
    std::vector<float> px(n * nc);
    for (size_t k = 0; k < n; ++k) {
        float* p = &px[k * nc];
        for (int c = 0; c < 3; ++c) {
            p[c] = r.beauty[3 * k + c];
            p[3 + c] = r.albedo[3 * k + c];
            p[6 + c] = r.normal[3 * k + c];
        }
        p[9] = r.depth[k];
        p[10] = r.spp[k];
        p[11] = r.variance[k];
        if (with_sums)
            for (int q = 0; q < kSumQuantities; ++q) fixed_to_pieces(r.sums.pixel(k)[q], p + 12 + q * kFixedPieces);
    }
    return write_image_file(file, spec, OIIO::TypeDesc::FLOAT, px.data(), error);
}

bool write_display(const RenderResult& r, const std::filesystem::path& file, std::string& error) {
    if (r.width <= 0 || r.height <= 0) {
        error = "cannot write '" + file.string() + "': empty image";
        return false;
    }
    const size_t n = size_t(r.width) * r.height;
    std::vector<uint8_t> px(n * 3);
    for (size_t k = 0; k < n * 3; ++k) px[k] = uint8_t(std::lround(srgb_encode(r.beauty[k]) * 255.f));
    OIIO::ImageSpec spec(r.width, r.height, 3, OIIO::TypeDesc::UINT8);
    spec.attribute("oiio:ColorSpace", "sRGB");
    add_metadata(spec, r);
    return write_image_file(file, spec, OIIO::TypeDesc::UINT8, px.data(), error);
}

bool write_render(const RenderResult& r, const std::filesystem::path& file, std::string& error) {
    std::string ext = file.extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    return ext == ".exr" ? write_exr(r, file, error) : write_display(r, file, error);
}

std::string sum_channel_name(int quantity, int piece) {
    return "sum" + std::to_string(piece) + "." + kSumNames[quantity];
}

OIIO::ImageBuf beauty_image(const RenderResult& r) {
    OIIO::ImageBuf buf(OIIO::ImageSpec(std::max(r.width, 1), std::max(r.height, 1), 3, OIIO::TypeDesc::FLOAT));
    if (r.width > 0 && r.height > 0) buf.set_pixels(buf.roi(), OIIO::TypeDesc::FLOAT, r.beauty.data());
    return buf;
}

}  // namespace matgraph::render::trace
