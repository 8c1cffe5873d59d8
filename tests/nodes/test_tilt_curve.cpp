// tilt_curve: presets, monotone cubic evaluation, validation (SPEC 6: x = theta/(pi/2)).
#include <gtest/gtest.h>

#include <map>

#include "graph/registry.h"
#include "nodes/common.h"
#include "nodes/specular/tilt_curve.h"

using namespace matgraph;
using namespace matgraph::nodes;

TEST(TiltCurve, IdentityLut) {
    const auto lut = curve_lut(Curve{}, 256);
    ASSERT_EQ(lut.size(), 256u);
    for (int i = 0; i < 256; ++i) EXPECT_NEAR(lut[i], i / 255.f, 1e-6f);
    const auto id = curve_lut(tilt_preset_curve(TiltPreset::identity, 0.7f), 64);
    for (int i = 0; i < 64; ++i) EXPECT_NEAR(id[i], i / 63.f, 1e-6f);
}

TEST(TiltCurve, ShrinkIsAboveGrowIsBelow) {
    const Curve shrink = tilt_preset_curve(TiltPreset::shrink, 0.8f);
    const Curve grow = tilt_preset_curve(TiltPreset::grow, 0.8f);
    EXPECT_EQ(check_curve(shrink), "");
    EXPECT_EQ(check_curve(grow), "");
    const auto ls = curve_lut(shrink, 257), lg = curve_lut(grow, 257);
    EXPECT_FLOAT_EQ(ls.front(), 0.f);
    EXPECT_FLOAT_EQ(ls.back(), 1.f);
    EXPECT_FLOAT_EQ(lg.back(), 1.f);
    for (int i = 1; i < 256; ++i) {
        const float x = i / 256.f;
        EXPECT_GT(ls[i], x);
        EXPECT_LT(lg[i], x);
        EXPECT_GE(ls[i], ls[i - 1]);
        EXPECT_GE(lg[i], lg[i - 1]);
    }
    EXPECT_NEAR(curve_eval(shrink, 0.5f), 0.5f + 0.8f * 0.25f, 1e-6f);
    // Strength scales the effect.
    EXPECT_LT(curve_eval(tilt_preset_curve(TiltPreset::shrink, 0.2f), 0.5f), curve_eval(shrink, 0.5f));
}

TEST(TiltCurve, MonotoneCubicInterpolates) {
    // Steep data where an ordinary cubic spline overshoots: Fritsch–Carlson must stay monotone.
    Curve c;
    c.points = {{0.f, 0.f}, {0.4f, 0.1f}, {0.5f, 0.9f}, {1.f, 1.f}};
    ASSERT_EQ(check_curve(c), "");
    for (const auto& p : c.points) EXPECT_NEAR(curve_eval(c, p.x), p.y, 1e-6f);
    const auto lut = curve_lut(c, 1001);
    for (size_t i = 1; i < lut.size(); ++i) {
        ASSERT_GE(lut[i], lut[i - 1] - 1e-7f) << i;
        ASSERT_LE(lut[i], 1.f);
    }
    // Flat segment stays flat (no bump between equal y).
    Curve flat;
    flat.points = {{0.f, 0.f}, {0.3f, 0.5f}, {0.7f, 0.5f}, {1.f, 1.f}};
    for (int i = 0; i <= 10; ++i) EXPECT_NEAR(curve_eval(flat, 0.3f + 0.04f * i), 0.5f, 1e-6f);
    // Linear interpolation is exactly linear between points; beyond the ends the curve is constant.
    Curve lin = c;
    lin.interpolation = "linear";
    EXPECT_NEAR(curve_eval(lin, 0.45f), 0.5f, 1e-6f);
    EXPECT_NEAR(curve_eval(lin, 0.2f), 0.05f, 1e-6f);
    Curve part;
    part.points = {{0.2f, 0.3f}, {0.8f, 0.6f}};
    EXPECT_FLOAT_EQ(curve_eval(part, 0.f), 0.3f);
    EXPECT_FLOAT_EQ(curve_eval(part, 1.f), 0.6f);
    const auto tc = to_tilt_curve(lin);
    EXPECT_TRUE(tc.linear);
    ASSERT_EQ(tc.points.size(), 4u);
    EXPECT_FLOAT_EQ(tc.points[2].second, 0.9f);
}

TEST(TiltCurve, ValidationRejectsBadCurves) {
    Curve c;
    c.points = {{0.f, 0.f}};
    EXPECT_NE(check_curve(c), "");
    c.points = {{0.f, 0.f}, {0.5f, 0.5f}, {0.5f, 0.7f}, {1.f, 1.f}};
    EXPECT_NE(check_curve(c).find("increasing"), std::string::npos);
    c.points = {{0.f, 0.f}, {1.f, 1.5f}};
    EXPECT_NE(check_curve(c), "");
    c.points = {{0.f, 0.f}, {1.f, 1.f}};
    c.interpolation = "bezier";
    EXPECT_NE(check_curve(c), "");
}

TEST(TiltCurve, Node) {
    const NodeDecl* d = Registry::global().find("tilt_curve");
    ASSERT_NE(d, nullptr);
    NodeContext ctx(*d, "tilt", {}, {{"preset", "grow"}, {"strength", 0.4}}, {}, nullptr);
    ASSERT_TRUE(d->kernel(ctx)) << ctx.error();
    const Value& v = ctx.outputs().at("curve");
    EXPECT_EQ(v.type(), types::curve);
    EXPECT_EQ(v.as<Curve>(), tilt_preset_curve(TiltPreset::grow, 0.4f));

    NodeContext custom(*d, "tilt", {}, {{"curve", {{0.0, 0.0}, {0.5, 0.8}, {1.0, 1.0}}}}, {}, nullptr);
    ASSERT_TRUE(d->kernel(custom)) << custom.error();
    EXPECT_NEAR(curve_eval(custom.outputs().at("curve").as<Curve>(), 0.5f), 0.8f, 1e-6f);

    // A curve with decreasing x is refused when the graph is validated, before any kernel runs.
    const ParamDecl* p = d->find_param("curve");
    ASSERT_NE(p, nullptr);
    EXPECT_NE(check_param_value(*p, nlohmann::json{{0.0, 0.0}, {0.6, 0.8}, {0.4, 1.0}}), "");
    EXPECT_EQ(check_param_value(*p, nlohmann::json{{0.0, 0.0}, {0.4, 0.8}, {1.0, 1.0}}), "");
}
