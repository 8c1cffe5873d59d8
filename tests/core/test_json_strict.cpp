// The strict JSON reader: duplicate keys and deep nesting refused with a location, key order kept on request.
#include <gtest/gtest.h>

#include "core/json_strict.h"

using namespace matgraph::core;

TEST(JsonStrict, DuplicateKeyIsRefusedWhereItIsWritten) {
    nlohmann::json j;
    std::string error;
    EXPECT_TRUE(parse_json_strict(R"({"a": 1, "b": {"a": 2}})", j, error)) << error;
    EXPECT_EQ(j["b"]["a"], 2);
    EXPECT_FALSE(parse_json_strict("{\"a\": 1,\n  \"a\": 2}", j, error));
    EXPECT_NE(error.find("line 2, column 3: duplicate key \"a\""), std::string::npos) << error;
    nlohmann::ordered_json o;
    EXPECT_FALSE(parse_json_strict("{\"x\": {\"k\": 1, \"k\": 1}}", o, error));
    EXPECT_NE(error.find("duplicate key \"k\""), std::string::npos) << error;
}

TEST(JsonStrict, OrderedParseKeepsTheTextsKeyOrderAndTheLimits) {
    nlohmann::ordered_json o;
    std::string error;
    ASSERT_TRUE(parse_json_strict(R"({"zeta": 1, "alpha": [true, null], "mid": {"b": 1.5, "a": "s"}})", o, error))
        << error;
    std::string keys;
    for (const auto& [k, v] : o.items()) keys += k + " ";
    EXPECT_EQ(keys, "zeta alpha mid ");
    EXPECT_EQ(o["mid"].begin().key(), "b");
    EXPECT_EQ(o["alpha"][0], true);
    JsonLimits limits;
    limits.max_depth = 3;
    EXPECT_FALSE(parse_json_strict("[[[[1]]]]", o, error, limits));
    EXPECT_NE(error.find("nested deeper than 3"), std::string::npos) << error;
    EXPECT_FALSE(parse_json_strict("{\"a\": 1} // note", o, error));
    limits = {};
    limits.allow_comments = true;
    EXPECT_TRUE(parse_json_strict("{\"a\": 1} // note", o, error, limits)) << error;
}
