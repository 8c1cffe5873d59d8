#include "nodes/interchange/gltf_export.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <map>
#include <random>

#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/read_file.h"
#include "nodes/common.h"
#include "nodes/image/image_edit.h"
#include "nodes/image/image_io.h"

namespace matgraph::nodes {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

OIIO::ImageBuf sized(OIIO::ImageBuf img, int size, std::string& error) {
    if (size <= 0 || (img.spec().width == size && img.spec().height == size)) return img;
    ResizeOptions ro;
    ro.width = size;
    ro.height = size;
    ro.filter = "triangle";
    OIIO::ImageBuf out;
    if (!resize(img, out, ro, error)) return {};
    return out;
}

bool write_png(const fs::path& file, const ExportImage& img, std::string& error) {
    SaveOptions so;
    so.kind = img.color ? ImageKind::color : ImageKind::data;
    so.bits = SaveBits::u8;
    return save_image(file, img.image, so, error);
}

void pad4(std::vector<char>& b, char with) {
    while (b.size() % 4) b.push_back(with);
}

template <class T>
void append(std::vector<char>& b, const std::vector<T>& v) {
    const char* p = reinterpret_cast<const char*>(v.data());
    b.insert(b.end(), p, p + v.size() * sizeof(T));
}

// The plane's vertex data, appended to `bin`; bufferViews and accessors added to `doc`.
void add_plane(json& doc, std::vector<char>& bin) {
    const std::vector<float> pos = {-0.5f, -0.5f, 0.f, 0.5f, -0.5f, 0.f, 0.5f, 0.5f, 0.f, -0.5f, 0.5f, 0.f};
    const std::vector<float> nrm = {0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1};
    const std::vector<float> tan = {1, 0, 0, 1, 1, 0, 0, 1, 1, 0, 0, 1, 1, 0, 0, 1};
    const std::vector<float> uv = {0, 1, 1, 1, 1, 0, 0, 0};  // (u, 1 - v): glTF's uv origin is the image's top
    const std::vector<uint16_t> idx = {0, 1, 2, 0, 2, 3};
    auto view = [&](size_t offset, size_t length, int target) {
        doc["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", offset}, {"byteLength", length}, {"target", target}});
        return doc["bufferViews"].size() - 1;
    };
    auto accessor = [&](size_t v, int type, size_t count, const char* kind) {
        doc["accessors"].push_back({{"bufferView", v}, {"componentType", type}, {"count", count}, {"type", kind}});
        return doc["accessors"].size() - 1;
    };
    size_t off = bin.size();
    append(bin, pos);
    const auto a_pos = accessor(view(off, pos.size() * 4, 34962), 5126, 4, "VEC3");
    doc["accessors"][a_pos]["min"] = {-0.5, -0.5, 0.0};
    doc["accessors"][a_pos]["max"] = {0.5, 0.5, 0.0};
    off = bin.size();
    append(bin, nrm);
    const auto a_nrm = accessor(view(off, nrm.size() * 4, 34962), 5126, 4, "VEC3");
    off = bin.size();
    append(bin, tan);
    const auto a_tan = accessor(view(off, tan.size() * 4, 34962), 5126, 4, "VEC4");
    off = bin.size();
    append(bin, uv);
    const auto a_uv = accessor(view(off, uv.size() * 4, 34962), 5126, 4, "VEC2");
    off = bin.size();
    append(bin, idx);
    const auto a_idx = accessor(view(off, idx.size() * 2, 34963), 5123, 6, "SCALAR");
    pad4(bin, 0);
    doc["meshes"] = json::array({{{"name", "plane"},
                                  {"primitives", json::array({{{"attributes",
                                                                {{"POSITION", a_pos},
                                                                 {"NORMAL", a_nrm},
                                                                 {"TANGENT", a_tan},
                                                                 {"TEXCOORD_0", a_uv}}},
                                                               {"indices", a_idx},
                                                               {"material", 0}}})}}});
}

}  // namespace

bool gltf_images(const PbrExport& p, int size, std::vector<ExportImage>& out, float& spec_factor,
                 std::string& error) {
    out.clear();
    const int w = p.width, h = p.height;
    const size_t n = size_t(w) * h;
    std::vector<float> mr(n * 3);
    for (size_t i = 0; i < n; ++i) {
        mr[i * 3] = 1.f;  // R is occlusion's channel in packed ORM maps; unused here
        mr[i * 3 + 1] = p.roughness[i];
        mr[i * 3 + 2] = p.metallic[i];
    }
    out.push_back({"basecolor", image_from_pixels(w, h, 3, p.base_color), true});
    out.push_back({"metallic_roughness", image_from_pixels(w, h, 3, mr), false});
    if (!p.normal.empty()) {
        std::vector<float> enc(p.normal.size());
        for (size_t i = 0; i < enc.size(); ++i) enc[i] = std::clamp(p.normal[i] * 0.5f + 0.5f, 0.f, 1.f);
        out.push_back({"normal", image_from_pixels(w, h, 3, enc), false});
    }
    if (p.anisotropic) {
        std::vector<float> an(n * 3);
        for (size_t i = 0; i < n; ++i) {
            an[i * 3] = 0.5f + 0.5f * std::cos(p.anisotropy_angle[i]);
            an[i * 3 + 1] = 0.5f + 0.5f * std::sin(p.anisotropy_angle[i]);
            an[i * 3 + 2] = p.anisotropy[i];
        }
        out.push_back({"anisotropy", image_from_pixels(w, h, 3, an), false});
    }
    spec_factor = 1.f;
    if (p.needs_specular) {
        for (float v : p.specular_color) spec_factor = std::max(spec_factor, v);
        std::vector<float> sc(p.specular_color);
        for (auto& v : sc) v = std::clamp(v / spec_factor, 0.f, 1.f);
        out.push_back({"specular_color", image_from_pixels(w, h, 3, sc), true});
    }
    for (auto& img : out) {
        img.image = sized(std::move(img.image), size, error);
        if (!img.image.initialized()) return false;
    }
    return true;
}

bool write_gltf(const PbrExport& p, const fs::path& file, int size, const std::string& name, std::string& error) {
    const bool glb = file.extension() == ".glb";
    if (!glb && file.extension() != ".gltf") {
        error = "write_gltf: " + file.string() + ": the extension must be .gltf or .glb";
        return false;
    }
    std::vector<ExportImage> images;
    float spec_factor = 1.f;
    if (!gltf_images(p, size, images, spec_factor, error)) return false;
    json doc = {{"asset", {{"version", "2.0"}, {"generator", "matgraph export"}}},
                {"scene", 0},
                {"scenes", json::array({{{"nodes", json::array({0})}}})},
                {"nodes", json::array({{{"mesh", 0}, {"name", name}}})},
                {"bufferViews", json::array()},
                {"accessors", json::array()},
                {"samplers", json::array({{{"magFilter", 9729}, {"minFilter", 9987}, {"wrapS", 10497}, {"wrapT", 10497}}})},
                {"textures", json::array()},
                {"images", json::array()}};
    std::vector<char> bin;
    add_plane(doc, bin);
    const fs::path dir = file.parent_path().empty() ? fs::path(".") : file.parent_path();
    const std::string stem = file.stem().string();
    std::map<std::string, size_t> tex;
    for (const auto& img : images) {
        const std::string png = stem + "_" + img.name + ".png";
        if (glb) {
            // The PNG bytes go into the binary chunk: write them to a temporary file, read them back.
            const fs::path tmp = dir / ("." + png + ".tmp" + std::to_string(std::random_device{}()) + ".png");
            if (!write_png(tmp, img, error)) return false;
            std::string bytes;
            // The PNG this export just wrote: no bound but memory (a 16384^2 texture is far above the
            // bound for files people give).
            const bool read = core::read_file_text(tmp, bytes, error, UINTMAX_MAX);
            std::error_code ignored;  // a stray hidden temporary is harmless; the export goes on
            fs::remove(tmp, ignored);
            if (!read) return false;
            const size_t off = bin.size();
            bin.insert(bin.end(), bytes.begin(), bytes.end());
            pad4(bin, 0);
            doc["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", off}, {"byteLength", bytes.size()}});
            doc["images"].push_back({{"bufferView", doc["bufferViews"].size() - 1}, {"mimeType", "image/png"}, {"name", img.name}});
        } else {
            if (!write_png(dir / png, img, error)) return false;
            doc["images"].push_back({{"uri", png}, {"name", img.name}});
        }
        doc["textures"].push_back({{"source", doc["images"].size() - 1}, {"sampler", 0}});
        tex[img.name] = doc["textures"].size() - 1;
    }
    json mat = {{"name", name},
                {"pbrMetallicRoughness",
                 {{"baseColorTexture", {{"index", tex["basecolor"]}}},
                  {"metallicRoughnessTexture", {{"index", tex["metallic_roughness"]}}},
                  {"metallicFactor", 1.0},
                  {"roughnessFactor", 1.0}}}};
    json used = json::array();
    if (tex.count("normal")) mat["normalTexture"] = {{"index", tex["normal"]}};
    if (tex.count("anisotropy")) {
        mat["extensions"]["KHR_materials_anisotropy"] = {
            {"anisotropyStrength", 1.0}, {"anisotropyRotation", 0.0}, {"anisotropyTexture", {{"index", tex["anisotropy"]}}}};
        used.push_back("KHR_materials_anisotropy");
    }
    if (tex.count("specular_color")) {
        mat["extensions"]["KHR_materials_specular"] = {
            {"specularFactor", 1.0},
            {"specularColorFactor", {spec_factor, spec_factor, spec_factor}},
            {"specularColorTexture", {{"index", tex["specular_color"]}}}};
        used.push_back("KHR_materials_specular");
    }
    if (!used.empty()) doc["extensionsUsed"] = used;
    doc["materials"] = json::array({mat});
    const std::string bin_name = stem + ".bin";
    doc["buffers"] = json::array({{{"byteLength", bin.size()}}});
    if (!glb) doc["buffers"][0]["uri"] = bin_name;

    // Each file through the one atomic writer: a failed export leaves no half-written file.
    std::string bytes;
    if (glb) {
        std::string js = doc.dump();
        while (js.size() % 4) js.push_back(' ');
        const uint32_t total = 12 + 8 + uint32_t(js.size()) + 8 + uint32_t(bin.size());
        auto u32 = [&](uint32_t v) { bytes.append(reinterpret_cast<const char*>(&v), 4); };
        u32(0x46546C67);  // "glTF"
        u32(2);
        u32(total);
        u32(uint32_t(js.size()));
        u32(0x4E4F534A);  // "JSON"
        bytes += js;
        u32(uint32_t(bin.size()));
        u32(0x004E4942);  // "BIN"
        bytes.append(bin.data(), bin.size());
    } else {
        bytes = doc.dump(2) + "\n";
        if (!core::write_file_atomic(dir / bin_name, std::string_view(bin.data(), bin.size()), error)) {
            error = "write_gltf: " + error;
            return false;
        }
    }
    if (!core::write_file_atomic(file, bytes, error)) {
        error = "write_gltf: " + error;
        return false;
    }
    return true;
}

}  // namespace matgraph::nodes
