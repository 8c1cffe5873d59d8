// docs/nodes.md is generated from the node declarations; this test fails as soon as the two disagree, so a
// changed node cannot ship with a stale reference.
#include <gtest/gtest.h>

#include <filesystem>
#include <sstream>

#include "support/test_support.h"

using namespace matgraph;

namespace {

// The first line where the two texts differ, both versions shown, for a failure message a person can act on.
std::string first_difference(const std::string& want, const std::string& got) {
    std::istringstream a(want), b(got);
    std::string la, lb;
    for (int line = 1;; ++line) {
        const bool more_a = bool(std::getline(a, la)), more_b = bool(std::getline(b, lb));
        if (!more_a && !more_b) return "the texts differ only in their line endings";
        if (!more_a || !more_b || la != lb) {
            return "first difference at line " + std::to_string(line) +
                   ":\n  generated: " + (more_a ? la : "<end of text>") +
                   "\n  docs/nodes.md: " + (more_b ? lb : "<end of file>");
        }
    }
}

}  // namespace

TEST(DocsNodes, NodeReferenceMatchesTheDeclarations) {
    const auto file = std::filesystem::path(MATGRAPH_SOURCE_DIR) / "docs" / "nodes.md";
    ASSERT_TRUE(std::filesystem::exists(file)) << file;
    // No plug-in folder: the reference documents the built-in nodes only.
    const test::CliResult r = test::run_cli("nodes --markdown", "env -u MATGRAPH_PLUGIN_PATH");
    ASSERT_EQ(r.code, 0) << r.err;
    ASSERT_FALSE(r.out.empty());
    const std::string on_disk = test::read_text(file);
    EXPECT_TRUE(r.out == on_disk) << "docs/nodes.md is stale; regenerate it with\n"
                                  << "  build/bin/matgraph nodes --markdown > docs/nodes.md\n"
                                  << first_difference(r.out, on_disk);
}
