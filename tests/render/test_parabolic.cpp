// Parabolic mapping (SPEC section 5): round trip and the solid-angle Jacobian.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "render/parabolic.h"
#include "test_brdf_util.h"

using namespace matgraph::render;

TEST(Parabolic, RoundTripDirectionDiscDirection) {
    std::mt19937 rng(5);
    float worst = 0.f;
    for (int i = 0; i < 100000; ++i) {
        glm::vec3 d = matgraph::test::random_sphere(rng);
        d.z = std::fabs(d.z);
        const glm::vec2 st = direction_to_disc(d);
        ASSERT_LE(glm::length(st), 1.0f + 1e-6f);
        const glm::vec3 back = disc_to_direction(ab_to_disc(disc_to_ab(st)));
        worst = std::max(worst, glm::length(back - d));
    }
    EXPECT_LT(worst, 2e-6f);
    EXPECT_NEAR(glm::length(direction_to_disc(glm::vec3(1, 0, 0))), 1.0f, 1e-6f);  // rim = 90 degrees
    EXPECT_EQ(direction_to_disc(glm::vec3(0, 0, 1)), glm::vec2(0.f));
    EXPECT_EQ(disc_to_ab(glm::vec2(0.f)), glm::vec2(0.5f));
}

TEST(Parabolic, JacobianIntegratesToTwoPi) {
    const int n = 2000;
    double sum_ab = 0.0, sum_st = 0.0;
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
            const glm::vec2 ab((i + 0.5f) / n, (j + 0.5f) / n);
            const glm::vec2 st = ab_to_disc(ab);
            if (glm::dot(st, st) > 1.0f) continue;
            sum_ab += disc_jacobian_ab(st) / (double(n) * n);
            sum_st += disc_jacobian_st(st) * 4.0 / (double(n) * n);
        }
    EXPECT_NEAR(sum_ab, 2 * M_PI, 2e-3);
    EXPECT_NEAR(sum_st, 2 * M_PI, 2e-3);
}
