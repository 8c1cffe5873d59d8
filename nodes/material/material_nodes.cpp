// matgraph — nodes/material/material_nodes.cpp: material_assemble, save_material, load_material,
// material_split.
#include "nodes/material/material_nodes.h"

#include <cmath>

#include "nodes/common.h"
#include "nodes/specular/tilt_curve.h"
#include "render/rotation.h"
#include "render/shading.h"

namespace matgraph::nodes {

namespace {

std::string size_text(const ImagePtr& img) {
    return std::to_string(img->spec().width) + "x" + std::to_string(img->spec().height);
}

render::ImagePtr share(OIIO::ImageBuf&& buf) { return std::make_shared<const OIIO::ImageBuf>(std::move(buf)); }

// Checks one optional input image: non-empty, allowed channel count, finite.
bool check_input(const ImagePtr& img, const std::string& port, std::initializer_list<int> channels,
                 std::string& error) {
    const auto& s = img->spec();
    if (s.width <= 0 || s.height <= 0) return error = "input '" + port + "': image is empty", false;
    bool ok = false;
    std::string want;
    for (int c : channels) {
        ok = ok || s.nchannels == c;
        want += (want.empty() ? "" : " or ") + std::to_string(c);
    }
    if (!ok)
        return error = "input '" + port + "': expected " + want + " channel(s), got " + std::to_string(s.nchannels),
               false;
    if (!all_finite(*img)) return error = "input '" + port + "': NaN/Inf pixels", false;
    return true;
}

// The first `c` channels of an image as float.
ImagePtr first_channels(const ImagePtr& img, int c) {
    if (img->spec().nchannels == c && img->spec().format == OIIO::TypeDesc::FLOAT) return img;
    const auto& s = img->spec();
    const auto px = read_pixels(*img);
    std::vector<float> out(size_t(s.width) * s.height * c);
    for (size_t i = 0; i < size_t(s.width) * s.height; ++i)
        for (int k = 0; k < c; ++k) out[i * c + k] = px[i * s.nchannels + std::min(k, s.nchannels - 1)];
    return share(image_from_pixels(s.width, s.height, c, out));
}

}  // namespace

OIIO::ImageBuf default_specular_map(int size) {
    size = std::max(size, 2);
    std::vector<float> px(size_t(size) * size * 3);
    const float sigma = 0.12f;
    for (int y = 0; y < size; ++y)
        for (int x = 0; x < size; ++x) {
            const float s = 2.0f * (x + 0.5f) / size - 1.0f, t = 1.0f - 2.0f * (y + 0.5f) / size;
            const float r2 = s * s + t * t;
            const float v = r2 <= 1.0f ? std::exp(-0.5f * r2 / (sigma * sigma)) : 0.0f;
            for (int c = 0; c < 3; ++c) px[(size_t(y) * size + x) * 3 + c] = v;
        }
    return image_from_pixels(size, size, 3, px);
}

bool assemble_material(const AssembleInputs& in, render::Material& out, std::string& error) {
    render::Material m;
    if (!in.diffuse) return error = "input 'diffuse': not connected (required)", false;
    if (!check_input(in.diffuse, "diffuse", {3, 4}, error)) return false;
    m.diffuse = render::Map(first_channels(in.diffuse, 3));

    // Every spatial image must share the diffuse map's size.
    auto same_size = [&](const ImagePtr& img, const char* port) {
        if (img->spec().width == in.diffuse->spec().width && img->spec().height == in.diffuse->spec().height)
            return true;
        error = std::string("input '") + port + "': " + size_text(img) + " but 'diffuse' is " + size_text(in.diffuse);
        return false;
    };
    auto data_map = [&](const ImagePtr& img, const char* port, float constant, render::Map& target) {
        if (!img) {
            target = render::Map(std::vector<float>{constant});
            return true;
        }
        if (!check_input(img, port, {1}, error) || !same_size(img, port)) return false;
        target = render::Map(first_channels(img, 1));
        return true;
    };
    if (!data_map(in.height, "height", in.height_constant, m.height)) return false;
    if (!data_map(in.specular_mask, "specular_mask", in.mask_constant, m.specular_mask)) return false;
    if (!data_map(in.fresnel, "fresnel", in.fresnel_constant, m.fresnel)) return false;

    if (in.rotation) {
        if (!check_input(in.rotation, "rotation", {1, 3}, error) || !same_size(in.rotation, "rotation")) return false;
        if (in.rotation->spec().nchannels == 3) {
            const auto& s = in.rotation->spec();
            const auto px = read_pixels(*in.rotation);
            std::vector<float> a(size_t(s.width) * s.height);
            for (size_t i = 0; i < a.size(); ++i) a[i] = render::rgb_to_rotation(px[i * 3], px[i * 3 + 1], px[i * 3 + 2]);
            m.rotation = render::Map(share(image_from_pixels(s.width, s.height, 1, a)));
        } else {
            m.rotation = render::Map(first_channels(in.rotation, 1));
        }
    }

    auto port_of = [&](size_t k) {
        return k < in.specular_ports.size() ? in.specular_ports[k] : "specular[" + std::to_string(k) + "]";
    };
    for (size_t k = 0; k < in.specular.size(); ++k) {
        const ImagePtr& s = in.specular[k];
        if (!s) return error = "input '" + port_of(k) + "': no image", false;
        if (!check_input(s, port_of(k), {3}, error)) return false;
        m.specular_maps.push_back(render::Map(first_channels(s, 3)));
    }
    if (m.specular_maps.empty()) m.specular_maps.push_back(render::Map(share(default_specular_map(64))));
    const int K = int(m.specular_maps.size());

    if (in.index) {
        const int c = in.index->spec().nchannels;
        if (c != K)
            return error = "input 'index': " + std::to_string(c) + " channel(s) but " + std::to_string(K) +
                           " specular colour map(s) connected",
                   false;
        if (!check_input(in.index, "index", {c}, error) || !same_size(in.index, "index")) return false;
        m.index = render::Map(first_channels(in.index, c));
    } else if (K > 1) {
        return error = "input 'index': not connected, but " + std::to_string(K) +
                       " specular colour maps are (an index map weights them)",
               false;
    }

    if (in.tilt) m.tilt = to_tilt_curve(*in.tilt);
    m.depth = in.depth;
    m.specular_scale = in.specular_scale;
    m.tiling_u = in.tiling_u;
    m.tiling_v = in.tiling_v;
    const auto problems = m.validate();
    if (!problems.empty()) {
        error = problems.front();
        if (error.rfind("tilt", 0) == 0) error = "input 'tilt': " + error;
        return false;
    }
    out = std::move(m);
    return true;
}

std::pair<int, int> material_size(const render::Material& m) {
    for (const render::Map* p : {&m.diffuse, &m.height, &m.specular_mask, &m.fresnel, &m.index, &m.rotation})
        if (p->image) return {p->image->spec().width, p->image->spec().height};
    return {0, 0};
}

OIIO::ImageBuf map_to_image(const render::Map& m, int width, int height) {
    if (m.image) return to_float(*m.image);
    const int w = (width > 0 && height > 0) ? width : 1, h = (width > 0 && height > 0) ? height : 1;
    const int c = std::max(1, int(m.constant.size()));
    std::vector<float> px(size_t(w) * h * c, 0.0f);
    for (size_t i = 0; i < size_t(w) * h; ++i)
        for (int k = 0; k < int(m.constant.size()); ++k) px[i * c + k] = m.constant[size_t(k)];
    return image_from_pixels(w, h, c, px);
}

namespace {

namespace t = matgraph::types;

struct AssembleParams {
    float depth, specular_scale, tiling_u, tiling_v, mask_constant, fresnel_constant, height_constant;
};

const NodeRegistrar reg_assemble([] {
    using P = AssembleParams;
    NodeDecl d("material_assemble", "material",
               "Assembles a material (SPEC 2) from its maps; absent inputs become constants, no specular map "
               "gives one soft white lobe.");
    d.input("diffuse", t::image, "diffuse albedo C_d, linear RGB")
        .input("height", t::image, "height, 1 channel, 0..1 (absent: height_constant)", true)
        .input("specular_mask", t::image, "specular mask C_mask, 1 channel (absent: mask_constant)", true)
        .input("fresnel", t::image, "Fresnel r0, 1 channel (absent: fresnel_constant)", true)
        .input("index", t::image, "K channels weighting the K specular maps (needed when K > 1)", true)
        .input("rotation", t::image, "1-channel radians or 3-channel hue RGB (absent: 0)", true)
        .input_list("specular", t::image, "specular colour maps S_0..S_K-1: parabolic RGB, in index order")
        .input("tilt", t::curve, "tilt curve T (absent: identity)", true)
        .param_float(&P::depth, "depth", 0.02, 0.0, 10.0, "height range in texture widths")
        .param_float(&P::specular_scale, "specular_scale", 1.0, 0.0, 1000.0, "multiplies the specular term")
        .param_float(&P::tiling_u, "tiling_u", 1.0, 1e-3, 1e4, "texture repeats along u")
        .param_float(&P::tiling_v, "tiling_v", 1.0, 1e-3, 1e4, "texture repeats along v")
        .param_float(&P::mask_constant, "mask_constant", 1.0, 0.0, 1.0, "specular mask when 'specular_mask' is absent")
        .param_float(&P::fresnel_constant, "fresnel_constant", 0.04, 0.0, 1.0, "r0 when 'fresnel' is absent")
        .param_float(&P::height_constant, "height_constant", 0.5, 0.0, 1.0, "height when 'height' is absent")
        .output("material", kMaterialType, "the material");
    d.set_kernel<P>([](NodeContext& ctx, const P& p) {
        AssembleInputs in;
        in.diffuse = ctx.input_image("diffuse");
        in.height = ctx.input_image("height");
        in.specular_mask = ctx.input_image("specular_mask");
        in.fresnel = ctx.input_image("fresnel");
        in.index = ctx.input_image("index");
        in.rotation = ctx.input_image("rotation");
        const auto& specular = ctx.input_list("specular");
        for (size_t k = 0; k < specular.size(); ++k) {
            in.specular.push_back(specular[k].shared<OIIO::ImageBuf>());
            in.specular_ports.push_back("specular[" + std::to_string(k) + "]");
        }
        if (ctx.has_input("tilt")) in.tilt = ctx.input("tilt").as<Curve>();
        in.depth = p.depth;
        in.specular_scale = p.specular_scale;
        in.tiling_u = p.tiling_u;
        in.tiling_v = p.tiling_v;
        in.mask_constant = p.mask_constant;
        in.fresnel_constant = p.fresnel_constant;
        in.height_constant = p.height_constant;
        render::Material m;
        std::string error;
        if (!assemble_material(in, m, error)) return ctx.fail(error);
        ctx.set_output("material", make_material(std::move(m)));
        return true;
    });
    return d;
}());

struct SaveMaterialParams : render::SaveOptions {
    std::filesystem::path dir;
};

const NodeRegistrar reg_save([] {
    using P = SaveMaterialParams;
    return NodeDecl("save_material", "material",
                    "Writes a material folder (material.json + one image per map), atomically.")
        .input("material", kMaterialType, "the material")
        .param_path<P>(&P::dir, "dir", "", "folder to write (replaced if it is a material folder)")
        .param_bool<P>(&P::sixteen_bit, "sixteen_bit", true, "16-bit PNGs (else 8-bit)")
        .output("dir", t::string, "the folder written (absolute)")
        .set_kernel<P>([](NodeContext& ctx, const P& p) {
            const auto* m = ctx.input_as<render::Material>("material");
            if (!m) return ctx.fail("input 'material': not a material");
            if (p.dir.empty()) return ctx.fail("parameter 'dir': empty");
            std::string error;
            if (!render::save_material(*m, p.dir, error, p)) return ctx.fail(error);
            std::error_code ec;
            ctx.set_output("dir",
                           make_string(std::filesystem::absolute(p.dir, ec).lexically_normal().string()));
            return true;
        });
}());

struct LoadMaterialParams {
    std::filesystem::path dir;
};

const NodeRegistrar reg_load([] {
    using P = LoadMaterialParams;
    return NodeDecl("load_material", "material", "Reads a material folder written by save_material.")
        .param_path(&P::dir, "dir", "", "material folder (with material.json)")
        .output("material", kMaterialType, "the material")
        .set_kernel<P>([](NodeContext& ctx, const P& p) {
            if (p.dir.empty()) return ctx.fail("parameter 'dir': empty");
            render::Material m;
            std::string error;
            if (!render::load_material(p.dir, m, error)) return ctx.fail(error);
            ctx.set_output("material", make_material(std::move(m)));
            return true;
        });
}());

const NodeRegistrar reg_split([] {
    NodeDecl d("material_split", "material",
               "A material's maps as images (constants expanded to the material's size), for previews and Python.");
    d.input("material", kMaterialType, "the material")
        .output("diffuse", t::image, "linear RGB")
        .output("height", t::image, "1 channel")
        .output("normal", t::image, "runtime Sobel normal (SPEC 3, wrap), 3 channels in [-1,1]")
        .output("specular_mask", t::image, "1 channel")
        .output("fresnel", t::image, "1 channel")
        .output("index", t::image, "K channels (1x1 weight 1 when the material has one map and no index)")
        .output("rotation", t::image, "radians, 1 channel")
        .output("rotation_hue", t::image, "hue-encoded rotation, RGB")
        .output("specular_count", t::int_, "number of specular colour maps K");
    for (int k = 0; k < kAssembleSpecularPorts; ++k)
        d.output("specular_" + std::to_string(k), t::image, "S_" + std::to_string(k) + " (1x1 black beyond K)");
    d.set_kernel([](NodeContext& ctx) {
        const auto* m = ctx.input_as<render::Material>("material");
        if (!m) return ctx.fail("input 'material': not a material");
        const auto [w, h] = material_size(*m);
        ctx.set_output_image("diffuse", map_to_image(m->diffuse, w, h));
        ctx.set_output_image("height", map_to_image(m->height, w, h));
        ctx.set_output_image("specular_mask", map_to_image(m->specular_mask, w, h));
        ctx.set_output_image("fresnel", map_to_image(m->fresnel, w, h));
        ctx.set_output_image("rotation", map_to_image(m->rotation, w, h));
        if (m->index.image || !m->index.constant.empty())
            ctx.set_output_image("index", map_to_image(m->index, w, h));
        else
            ctx.set_output_image("index", map_to_image(render::Map(std::vector<float>{1.0f}), 1, 1));
        {
            OIIO::ImageBuf rot = map_to_image(m->rotation, w, h);
            const auto& s = rot.spec();
            const auto px = read_pixels(rot);
            std::vector<float> rgb(size_t(s.width) * s.height * 3);
            for (size_t i = 0; i < size_t(s.width) * s.height; ++i) {
                const auto c = render::rotation_to_rgb(px[i * s.nchannels]);
                std::copy(c.begin(), c.end(), rgb.begin() + i * 3);
            }
            ctx.set_output_image("rotation_hue", image_from_pixels(s.width, s.height, 3, rgb));
        }
        {
            const render::Texture n = render::sobel_normal_texture(render::texture_from_map(m->height), m->depth);
            ctx.set_output_image("normal", image_from_pixels(n.width, n.height, 3, n.pixels));
        }
        ctx.set_output("specular_count", make_int(int64_t(m->specular_maps.size())));
        for (int k = 0; k < kAssembleSpecularPorts; ++k) {
            const std::string port = "specular_" + std::to_string(k);
            if (k < int(m->specular_maps.size()))
                ctx.set_output_image(port, map_to_image(m->specular_maps[size_t(k)], 0, 0));
            else
                ctx.set_output_image(port, image_from_pixels(1, 1, 3, {0.f, 0.f, 0.f}));
        }
        return true;
    });
    return d;
}());

}  // namespace

}  // namespace matgraph::nodes
