// The MaterialX writer of gltf_export.h.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <sstream>

#include "core/atomic_file.h"
#include "core/math.h"
#include "nodes/common.h"
#include "nodes/image/image_edit.h"
#include "nodes/image/image_io.h"
#include "nodes/interchange/gltf_export.h"

namespace matgraph::nodes {
namespace fs = std::filesystem;

namespace {

std::string xml_escape(const std::string& s) {
    std::string o;
    for (char c : s) {
        switch (c) {
            case '&': o += "&amp;"; break;
            case '<': o += "&lt;"; break;
            case '>': o += "&gt;"; break;
            case '"': o += "&quot;"; break;
            default: o += c;
        }
    }
    return o;
}

// MaterialX names: letters, digits and underscores, not starting with a digit.
std::string mx_name(const std::string& s) {
    std::string o;
    for (char c : s) o += std::isalnum(static_cast<unsigned char>(c)) ? c : '_';
    if (o.empty() || std::isdigit(static_cast<unsigned char>(o[0]))) o = "m_" + o;
    return o;
}

std::string num(double v) {
    std::ostringstream s;
    s.precision(6);
    s << v;
    return s.str();
}

class Doc {
public:
    std::ostringstream x;
    void image(const std::string& node, const std::string& type, const std::string& file, bool srgb) {
        x << "  <image name=\"" << node << "\" type=\"" << type << "\">\n"
          << "    <input name=\"file\" type=\"filename\" value=\"" << xml_escape(file) << "\""
          << (srgb ? " colorspace=\"srgb_texture\"" : "") << " />\n  </image>\n";
    }
    // A node with inputs given as (name, type, "=value" or nodename).
    void node(const std::string& cat, const std::string& name, const std::string& type,
              const std::vector<std::array<std::string, 3>>& inputs) {
        x << "  <" << cat << " name=\"" << name << "\" type=\"" << type << "\">\n";
        for (const auto& [in, t, v] : inputs) {
            x << "    <input name=\"" << in << "\" type=\"" << t << "\" ";
            if (!v.empty() && v[0] == '=') x << "value=\"" << xml_escape(v.substr(1)) << "\"";
            else x << "nodename=\"" << v << "\"";
            x << " />\n";
        }
        x << "  </" << cat << ">\n";
    }
};

struct Writer {
    fs::path dir;
    std::string stem;
    int size = 0;
    std::string error;
    // Writes one PNG beside the document and returns its file name ("" on failure).
    std::string png(const std::string& name, const OIIO::ImageBuf& img, bool color) {
        const std::string file = stem + "_" + name + ".png";
        OIIO::ImageBuf out = img;
        if (size > 0 && (img.spec().width != size || img.spec().height != size)) {
            ResizeOptions ro;
            ro.width = ro.height = size;
            ro.filter = "triangle";
            if (!resize(img, out, ro, error)) return "";
        }
        SaveOptions so;
        so.kind = color ? ImageKind::color : ImageKind::data;
        so.bits = SaveBits::u8;
        return save_image(dir / file, out, so, error) ? file : "";
    }
};

}  // namespace

bool write_materialx(const render::Material& m, const PbrExport& p, const fs::path& file, int size, bool lossless,
                     const std::string& name, std::string& error) {
    if (file.extension() != ".mtlx") {
        error = "write_materialx: " + file.string() + ": the extension must be .mtlx";
        return false;
    }
    Writer wr{file.parent_path().empty() ? fs::path(".") : file.parent_path(), file.stem().string(), size, ""};
    const int w = p.width, h = p.height;
    const size_t n = size_t(w) * h, K = p.lobes.size();
    const std::string base = mx_name(name);
    Doc d;
    d.x << "<?xml version=\"1.0\"?>\n<materialx version=\"1.38\" colorspace=\"lin_rec709\">\n";
    auto grey = [&](const std::string& nm, const std::vector<float>& v) {
        return wr.png(nm, image_from_pixels(w, h, 1, v), false);
    };
    bool ok = true;
    auto need = [&](const std::string& got) {
        ok = ok && !got.empty();
        return got;
    };
    if (!p.normal.empty()) {
        std::vector<float> enc(p.normal.size());
        for (size_t i = 0; i < enc.size(); ++i) enc[i] = std::clamp(p.normal[i] * 0.5f + 0.5f, 0.f, 1.f);
        d.image("normal_tex", "vector3", need(wr.png("normal", image_from_pixels(w, h, 3, enc), false)), false);
        d.node("normalmap", "normalmap", "vector3", {{"in", "vector3", "normal_tex"}});
    }
    const bool has_normal = !p.normal.empty();
    if (!lossless) {
        // standard_surface: roughness and anisotropy in its own convention (mx_roughness_anisotropy:
        // alpha_x = r^2 / sqrt(1 - a), alpha_y = r^2 sqrt(1 - a)) from the KHR ones.
        std::vector<float> rough(n), aniso(n), rot(n), metal(p.metallic), sc(p.specular_color);
        float spec = 1.f;
        for (float v : sc) spec = std::max(spec, v);
        for (auto& v : sc) v = std::clamp(v / spec, 0.f, 1.f);
        for (size_t i = 0; i < n; ++i) {
            const double ab = std::max(double(p.roughness[i]) * p.roughness[i], 1e-6);
            const double s = p.anisotropy[i], at = ab + (1.0 - ab) * s * s;
            rough[i] = float(std::pow(at * ab, 0.25));
            aniso[i] = float(std::clamp(1.0 - ab / at, 0.0, 0.98));
            // specular_rotation: 0..1 for 0..360 degrees of the anisotropy direction.
            double turns = p.anisotropy_angle[i] / kTwoPi;
            rot[i] = float(turns - std::floor(turns));
        }
        d.image("base_color", "color3", need(wr.png("basecolor", image_from_pixels(w, h, 3, p.base_color), true)), true);
        d.image("metalness", "float", need(grey("metalness", metal)), false);
        d.image("roughness", "float", need(grey("roughness", rough)), false);
        d.image("specular_color", "color3", need(wr.png("specular_color", image_from_pixels(w, h, 3, sc), true)), true);
        std::vector<std::array<std::string, 3>> in = {{"base", "float", "=1"},
                                                      {"base_color", "color3", "base_color"},
                                                      {"metalness", "float", "metalness"},
                                                      {"specular", "float", "=" + num(spec)},
                                                      {"specular_color", "color3", "specular_color"},
                                                      {"specular_roughness", "float", "roughness"},
                                                      {"specular_IOR", "float", "=1.5"}};
        if (p.anisotropic) {
            d.image("anisotropy", "float", need(grey("anisotropy", aniso)), false);
            d.image("rotation", "float", need(grey("rotation", rot)), false);
            in.push_back({"specular_anisotropy", "float", "anisotropy"});
            in.push_back({"specular_rotation", "float", "rotation"});
        }
        if (has_normal) in.push_back({"normal", "vector3", "normalmap"});
        d.node("standard_surface", base + "_surface", "surfaceshader", in);
    } else {
        // Eq. 3 as a sum: diffuse + sum_k w_k * GGX_k (tangent turned by the rotation map).
        const auto diffuse = map_values(m.diffuse, w, h, 3), r0 = map_values(m.fresnel, w, h, 1),
                   mask = map_values(m.specular_mask, w, h, 1), delta = map_values(m.rotation, w, h, 1);
        std::vector<float> f0(n), rot(n);
        for (size_t i = 0; i < n; ++i) {
            f0[i] = std::clamp(r0[i] * mask[i] * m.specular_scale, 0.f, 1.f);
            const double turns = -delta[i] / kTwoPi;
            rot[i] = float(turns - std::floor(turns));
        }
        d.image("diffuse", "color3", need(wr.png("diffuse", image_from_pixels(w, h, 3, diffuse), true)), true);
        d.image("f0", "float", need(grey("f0", f0)), false);
        d.image("rotation", "float", need(grey("rotation", rot)), false);
        std::vector<std::array<std::string, 3>> din = {{"color", "color3", "diffuse"}};
        if (has_normal) din.push_back({"normal", "vector3", "normalmap"});
        d.node("oren_nayar_diffuse_bsdf", "diffuse_bsdf", "BSDF", din);
        d.node("tangent", "tangent_in", "vector3", {{"space", "string", "=world"}});
        d.node("multiply", "rotation_deg", "float", {{"in1", "float", "rotation"}, {"in2", "float", "=360"}});
        const auto index = K > 1 ? map_values(m.index, w, h, int(K)) : std::vector<float>();
        std::string sum = "diffuse_bsdf";
        for (size_t k = 0; k < K; ++k) {
            const std::string ks = std::to_string(k);
            const auto& lf = p.lobes[k];
            std::vector<float> wk(n, 1.f);
            for (size_t i = 0; i < n && K > 1; ++i) wk[i] = index[i * K + k];
            d.image("weight_" + ks, "float", need(grey("weight_" + ks, wk)), false);
            d.node("add", "angle_" + ks, "float",
                   {{"in1", "float", "rotation_deg"}, {"in2", "float", "=" + num(lf.lobe.angle * 180.0 / kPiD)}});
            std::vector<std::array<std::string, 3>> tin = {{"in", "vector3", "tangent_in"}, {"amount", "float", "angle_" + ks}};
            tin.push_back(has_normal ? std::array<std::string, 3>{"axis", "vector3", "normalmap"}
                                     : std::array<std::string, 3>{"axis", "vector3", "=0, 0, 1"});
            d.node("rotate3d", "tangent_" + ks, "vector3", tin);
            const std::string col = num(lf.color[0]) + ", " + num(lf.color[1]) + ", " + num(lf.color[2]);
            d.node("multiply", "color0_" + ks, "color3", {{"in1", "color3", "=" + col}, {"in2", "float", "f0"}});
            const double ab = std::max(double(lf.lobe.roughness) * lf.lobe.roughness, 1e-6);
            const double at = ab + (1.0 - ab) * lf.lobe.anisotropy * lf.lobe.anisotropy;
            std::vector<std::array<std::string, 3>> lin = {{"weight", "float", "weight_" + ks},
                                                           {"color0", "color3", "color0_" + ks},
                                                           {"color90", "color3", "=" + col},
                                                           {"exponent", "float", "=5"},
                                                           {"roughness", "vector2", "=" + num(at) + ", " + num(ab)},
                                                           {"tangent", "vector3", "tangent_" + ks},
                                                           {"distribution", "string", "=ggx"}};
            if (has_normal) lin.push_back({"normal", "vector3", "normalmap"});
            d.node("generalized_schlick_bsdf", "lobe_" + ks, "BSDF", lin);
            d.node("add", "sum_" + ks, "BSDF", {{"in1", "BSDF", sum}, {"in2", "BSDF", "lobe_" + ks}});
            sum = "sum_" + ks;
        }
        d.node("surface", base + "_surface", "surfaceshader", {{"bsdf", "BSDF", sum}, {"opacity", "float", "=1"}});
    }
    d.node("surfacematerial", base, "material", {{"surfaceshader", "surfaceshader", base + "_surface"}});
    d.x << "</materialx>\n";
    if (!ok) {
        error = "write_materialx: " + wr.error;
        return false;
    }
    if (!core::write_file_atomic(file, d.x.str(), error)) {
        error = "write_materialx: " + error;
        return false;
    }
    return true;
}

}  // namespace matgraph::nodes
