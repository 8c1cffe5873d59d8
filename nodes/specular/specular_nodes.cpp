// The graph adapters of the specular family (SPEC section 7, steps 4-7). Each node declares its ports and
// parameters once and calls the free function of its header.
#include <cmath>
#include <optional>
#include <utility>
#include <vector>

#include "nodes/common.h"
#include "nodes/specular/mask_fresnel.h"
#include "nodes/specular/rotation_ops.h"
#include "nodes/specular/segmentation.h"
#include "nodes/specular/specular_lobe.h"
#include "nodes/specular/tilt_curve.h"

namespace matgraph::nodes {
namespace {

using matgraph::NodeContext;
using matgraph::NodeDecl;
namespace t = matgraph::types;

// segmentation_to_index's "mode": soft weights are SegmentationOptions::feather > 0.
enum class WeightMode { hard, feathered };

struct SegmentationParams : SegmentationOptions {
    WeightMode mode;
};

const matgraph::NodeRegistrar reg_segmentation([] {
    using P = SegmentationParams;
    return NodeDecl("segmentation_to_index", "specular",
                    "Index map from a k-means colour segmentation of the diffuse map in CIELAB (SPEC 7.4).")
        .input("diffuse", t::image, "linear diffuse colour, 3 channels (1 = grey)")
        .param_int<P>(&P::k, "k", 4, 1, kMaxSegments, "number of classes (ignored when auto_k)")
        .param_bool<P>(&P::auto_k, "auto_k", false,
                       "choose the smallest K in 1..max_k that explains the image")
        .param_int<P>(&P::max_k, "max_k", kMaxSegments, 1, kMaxSegments, "auto_k: largest K tried")
        .param_float<P>(&P::explained, "explained", 0.9, 0.0, 1.0,
                        "auto_k: explained variance (1 - within/total) to reach")
        .param_enum<P>(&P::mode, "mode", WeightMode::hard,
                       {{"hard", WeightMode::hard}, {"feathered", WeightMode::feathered}},
                       "one-hot weights, or soft weights by colour distance")
        .param_float<P>(&P::feather, "feather", 5.0, 0.01, 100.0,
                        "feathered: softmax temperature in Lab Delta E (larger = softer transitions)")
        .param_int<P>(&P::smooth_radius, "smooth_radius", 0, 0, 64,
                      "box-filter radius in pixels applied to the weights (0 = none)")
        .param_int<P>(&P::max_samples, "max_samples", 65536, 256, 16777216,
                      "pixels used for the k-means iterations")
        .param_int<P>(&P::seed, "seed", 1, 0, 2147483647, "seed of the sampling and k-means++ initialisation")
        .param_int<P>(&P::restarts, "restarts", 1, 1, 32,
                      "k-means++ starts; the best (lowest within-class variance) is kept")
        .output("index", t::image, "K channels, weights summing to 1; channel 0 = darkest class")
        .output("labels", t::image, "1 channel, class id 0..K-1 as float")
        .output("palette", t::image, "K x 1 RGB: the mean linear colour of each class")
        .set_kernel<P>([](NodeContext& ctx, const P& p) {
            const ImagePtr img = ctx.input_image("diffuse");
            if (!require_image(ctx, "diffuse", img)) return false;
            SegmentationOptions o = p;
            if (p.mode == WeightMode::hard) o.feather = 0.f;
            SegmentationResult r;
            std::string error;
            if (!segmentation_to_index(*img, o, r, error)) return ctx.fail(error);
            ctx.set_output_image("index", std::move(r.index));
            ctx.set_output_image("labels", std::move(r.labels));
            ctx.set_output_image("palette", std::move(r.palette));
            return true;
        });
});

struct MaskFresnelParams {
    float mask_brightness, mask_contrast;
    bool mask_invert;
    float fresnel_brightness, fresnel_contrast;
    bool fresnel_invert;
    bool normalize;
};

const matgraph::NodeRegistrar reg_mask_fresnel([] {
    using P = MaskFresnelParams;
    return NodeDecl(
               "mask_fresnel_init", "specular",
               "Specular mask and Fresnel r0 from the luminance of diffuse, each with brightness/contrast "
               "(SPEC 7.5).")
        .input("diffuse", t::image, "linear diffuse colour (3 channels) or a luminance (1 channel)")
        .param_float(&P::mask_brightness, "mask_brightness", 0.0, -1.0, 1.0,
                     "mask: offset added after contrast")
        .param_float(&P::mask_contrast, "mask_contrast", 1.0, 0.0, 20.0, "mask: slope around 0.5")
        .param_bool(&P::mask_invert, "mask_invert", false, "mask: 1 - value")
        .param_float(&P::fresnel_brightness, "fresnel_brightness", 0.0, -1.0, 1.0,
                     "Fresnel r0: offset added after contrast")
        .param_float(&P::fresnel_contrast, "fresnel_contrast", 1.0, 0.0, 20.0, "Fresnel r0: slope around 0.5")
        .param_bool(&P::fresnel_invert, "fresnel_invert", false, "Fresnel r0: 1 - value")
        .param_bool(&P::normalize, "normalize", false,
                    "stretch the luminance from its 1st..99th percentile to 0..1 first (for dark photos)")
        .output("mask", t::image, "specular mask, 1 channel, 0..1")
        .output("fresnel", t::image, "Fresnel r0, 1 channel, 0..1")
        .set_kernel<P>([](NodeContext& ctx, const P& p) {
            const ImagePtr img = ctx.input_image("diffuse");
            if (!require_image(ctx, "diffuse", img)) return false;
            const Levels ml{p.mask_brightness, p.mask_contrast, p.mask_invert};
            const Levels fl{p.fresnel_brightness, p.fresnel_contrast, p.fresnel_invert};
            OIIO::ImageBuf mask, fresnel;
            std::string error;
            if (!mask_fresnel_init(*img, ml, fl, mask, fresnel, error, p.normalize)) return ctx.fail(error);
            ctx.set_output_image("mask", std::move(mask));
            ctx.set_output_image("fresnel", std::move(fresnel));
            return true;
        });
});

const matgraph::NodeRegistrar reg_rotation_encode([] {
    using P = RotationFieldOptions;
    return NodeDecl("hsv_rotation_encode", "specular",
                    "Rotation map from an angle field, encoded as hue (SPEC 6, 7.6). Angles go from +u "
                    "towards +v.")
        .input("direction", t::image, "direction_image field: 2- or 3-channel vectors (flow map, normal xy)",
               true)
        .param_enum(
            &P::field, "field", RotationField::constant, kRotationFieldNames,
            "constant angle, away from the centre, tangent to circles around it, or a direction image")
        .param_float(&P::angle_deg, "angle", 0.0, -360.0, 360.0, "constant field: angle in degrees")
        .param_float(&P::centre_u, "centre_u", 0.5, -10.0, 10.0, "radial/circular: centre u")
        .param_float(&P::centre_v, "centre_v", 0.5, -10.0, 10.0, "radial/circular: centre v (up)")
        .param_int(&P::width, "width", 256, 1, 16384, "output width (not for direction_image)")
        .param_int(&P::height, "height", 256, 1, 16384, "output height (not for direction_image)")
        .param_float(&P::offset_deg, "offset", 0.0, -360.0, 360.0, "degrees added to every angle")
        .param_bool(&P::invert, "invert", false,
                    "negate the angle (offset included): the paper's 'inverted rotation'")
        .param_bool(&P::direction_encoded, "direction_encoded", false,
                    "direction image stores v*0.5+0.5 (a normal map file)")
        .param_bool(&P::direction_directx, "direction_directx", false,
                    "direction image's y points down the image")
        .output("rotation", t::image, "hue-encoded rotation, RGB")
        .output("angle", t::image, "rotation in radians [0, 2pi), 1 channel")
        .set_kernel<P>([](NodeContext& ctx, const P& o) {
            const ImagePtr dir = ctx.input_image("direction");
            if (o.field == RotationField::direction && !require_image(ctx, "direction", dir)) return false;
            OIIO::ImageBuf angle;
            std::string error;
            if (!rotation_angle_field(o, dir.get(), angle, error)) return ctx.fail(error);
            ctx.set_output_image("rotation", rotation_angle_to_hue(angle));
            ctx.set_output_image("angle", std::move(angle));
            return true;
        });
});

const matgraph::NodeRegistrar reg_rotation_decode([] {
    return NodeDecl("hsv_rotation_decode", "specular",
                    "Hue-encoded rotation map to its angle and its filtering-safe (cos, sin) form (SPEC 6).")
        .input("rotation", t::image, "hue-encoded RGB; achromatic pixels mean 0")
        .output("angle", t::image, "radians [0, 2pi), 1 channel")
        .output("cossin", t::image, "(cos, sin) of the angle, 2 channels: filter or resize this, not the hue")
        .set_kernel([](NodeContext& ctx) {
            const ImagePtr img = ctx.input_image("rotation");
            if (!require_image(ctx, "rotation", img)) return false;
            if (img->spec().nchannels < 3)
                return ctx.fail("input 'rotation': expected RGB (3 or 4 channels)");
            if (!all_finite(*img)) return ctx.fail("input 'rotation': has a NaN/Inf pixel");
            ctx.set_output_image("angle", rotation_hue_to_angle(*img));
            ctx.set_output_image("cossin", rotation_hue_to_cossin(*img));
            return true;
        });
});

// tilt_curve's "preset": the curve parameter (no preset), or one of kTiltPresetNames.
using TiltChoice = std::optional<TiltPreset>;

std::vector<std::pair<std::string, TiltChoice>> tilt_choices() {
    std::vector<std::pair<std::string, TiltChoice>> c = {{"curve", std::nullopt}};
    for (const auto& [name, preset] : kTiltPresetNames) c.emplace_back(name, preset);
    return c;
}

struct TiltParams {
    TiltChoice preset;
    Curve curve;
    float strength;
};

const matgraph::NodeRegistrar reg_tilt_curve([] {
    using P = TiltParams;
    return NodeDecl("tilt_curve", "specular",
                    "Tilt curve T: theta/(pi/2) -> [0,1] (SPEC 6); above the identity the highlight shrinks.")
        .param_enum(&P::preset, "preset", TiltChoice{}, tilt_choices(),
                    "'curve' uses the curve parameter; the others are x +- strength x(1-x)")
        .param_curve(&P::curve, "curve", Curve{}, "control points in [0,1]^2, x increasing (preset 'curve')")
        .param_float(&P::strength, "strength", 0.5, 0.0, 1.0, "shrink/grow amount")
        .output("curve", t::curve, "the tilt curve")
        .set_kernel<P>([](NodeContext& ctx, const P& p) {
            Curve c;
            if (!p.preset) {
                c = p.curve;
                const std::string why = check_curve(c);
                if (!why.empty()) return ctx.fail("parameter 'curve': " + why);
            } else {
                c = tilt_preset_curve(*p.preset, p.strength);
            }
            ctx.set_output("curve", make_curve(std::move(c)));
            return true;
        });
});

struct LobeParams : LobeOptions {
    PaintMode paint_mode;
};

const matgraph::NodeRegistrar reg_specular_lobe([] {
    using P = LobeParams;
    return NodeDecl("specular_lobe", "specular",
                    "Generated specular colour map S_k as a parabolic map (SPEC 5, 7.7): dot, ellipse, ring, "
                    "colour belt. Widths are half widths at half maximum, in degrees of the half vector.")
        .input("paint", t::image, "a painted parabolic map to add or multiply (resized to size)", true)
        .param_int<P>(&P::size, "size", 128, 2, 4096, "map width and height in pixels")
        .param_enum<P>(&P::shape, "shape", LobeShape::dot, kLobeShapeNames, "lobe shape")
        .param_color3<P>(&P::color, "color", Color3{1.f, 1.f, 1.f},
                         "linear RGB colour (color_belt: multiplies the hue wheel)")
        .param_float<P>(&P::intensity, "intensity", 1.0, 0.0, 1000.0, "peak value")
        .param_float<P>(&P::width_deg, "width", 10.0, 0.1, 180.0,
                        "dot/ring/color_belt: half width at half maximum, degrees")
        .param_float<P>(&P::width_x_deg, "width_x", 20.0, 0.1, 180.0,
                        "ellipse: half width along 'angle', degrees")
        .param_float<P>(&P::width_y_deg, "width_y", 5.0, 0.1, 180.0,
                        "ellipse: half width across 'angle', degrees")
        .param_float<P>(&P::angle_deg, "angle", 0.0, -360.0, 360.0,
                        "ellipse: orientation, degrees from +s towards +t")
        .param_float<P>(&P::theta_deg, "theta", 45.0, 0.0, 90.0,
                        "ring/color_belt: inclination of the ring, degrees")
        .param_bool<P>(&P::partial, "partial", false, "ring/color_belt: only between belt_start and belt_end")
        .param_float<P>(&P::belt_start_deg, "belt_start", 0.0, -360.0, 360.0,
                        "partial belt: first azimuth, degrees")
        .param_float<P>(&P::belt_end_deg, "belt_end", 180.0, -360.0, 360.0,
                        "partial belt: last azimuth (counter-clockwise), degrees")
        .param_float<P>(&P::belt_soft_deg, "belt_soft", 5.0, 0.0, 180.0,
                        "partial belt: fade at each end, degrees")
        .param_float<P>(&P::hue_offset_deg, "hue_offset", 0.0, -360.0, 360.0,
                        "color_belt: hue at azimuth 0, degrees")
        .param_enum<P>(&P::paint_mode, "paint_mode", PaintMode::add, kPaintModeNames,
                       "how 'paint' combines with the lobe")
        .output("map", t::image, "RGB parabolic map, linear; black outside the disc")
        .set_kernel<P>([](NodeContext& ctx, const P& p) {
            const ImagePtr paint = ctx.input_image("paint");
            if (paint && !require_image(ctx, "paint", paint)) return false;
            OIIO::ImageBuf map;
            std::string error;
            if (!specular_lobe(p, paint.get(), p.paint_mode, map, error)) return ctx.fail(error);
            ctx.set_output_image("map", std::move(map));
            return true;
        });
});

}  // namespace
}  // namespace matgraph::nodes
