// Load test: the default single-photo flow evaluated many times by one persistent evaluator, each time after
// a random parameter edit, as a technical artist dragging sliders for an afternoon. The resident memory must
// stop growing once the evaluator's cache is full (issue 13); under LeakSanitizer the same run checks
// every allocation is released.
//   MATGRAPH_SOAK_EVALS=N   how many evaluations (default 2000; docs/reliability.md quotes a 10,000 run)
//   MATGRAPH_SOAK_CSV=FILE  writes the resident and malloc heap sizes every 50 evaluations
#include <cstdlib>
#include <fstream>
#include <random>

#include <malloc.h>

#include <gtest/gtest.h>

#include "graph/edit.h"
#include "graph/evaluator.h"
#include "graph/memory.h"
#include "nodes/common.h"
#include "support/soak.h"
#include "support/test_support.h"

using namespace matgraph;
namespace fs = std::filesystem;

namespace {

int soak_evaluations() {
    const char* env = std::getenv("MATGRAPH_SOAK_EVALS");
    const int n = env ? std::atoi(env) : 0;
    return n > 0 ? n : 2000;
}

}  // namespace

TEST(Soak, DefaultFlowUnderRandomEditsKeepsMemoryFlat) {
    keep_freed_memory_for_reuse();  // as the command line, the studio and the Python module run
    nodes::ensure_registered();
    test::TempDir dir("soak");
    const fs::path photo = dir / "photo.png";
    OIIO::ImageBuf img = test::make_image(40, 40, 3, [](int x, int y, int c) {
        return (0.25f + 0.5f * float((x * 7 + y * 3) % 11) / 11.f) * (c == 1 ? 0.8f : 1.0f);
    });
    ASSERT_TRUE(img.write(photo.string(), OIIO::TypeDesc::UINT8));

    GraphEditor editor;
    std::string error;
    ASSERT_TRUE(GraphEditor::load(fs::path(MATGRAPH_SOURCE_DIR) / "samples/graphs/single_photo.json", editor, error))
        << error;
    ASSERT_TRUE(editor.set_param("photo", "file", photo.string()).ok);

    const GraphDocument original = editor.document();
    const int total = soak_evaluations();
    const int warm_up = std::max(50, total / 4);
    const char* csv_env = std::getenv("MATGRAPH_SOAK_CSV");
    std::ofstream csv;
    if (csv_env) csv.open(csv_env), csv << "evaluation,rss_mb,heap_in_use_mb,heap_arena_mb,heap_free_mb\n";

    Evaluator ev;
    std::mt19937 rng(13);
    test::ResidentGrowth rss_growth(warm_up);
    int failed_evaluations = 0;
    for (int i = 0; i < total; ++i) {
        test::ParamEdit edit;
        ASSERT_TRUE(test::random_param_edit(original, rng, edit));
        const EditResult r = editor.set_param(edit.node, edit.param, edit.value);
        ASSERT_TRUE(r.ok) << edit.node << "." << edit.param << " = " << edit.value.dump() << ": " << r.error;
        EvalResults results;
        const EvalReport rep = ev.evaluate(editor.document(), {"material.material"}, results);
        if (!rep.ok) {
            // A refused combination must say why; none is expected of values inside the declared ranges.
            ++failed_evaluations;
            ADD_FAILURE() << "evaluation " << i << " after " << edit.node << "." << edit.param << " = "
                          << edit.value.dump() << ": " << rep.summary();
        }
        const size_t rss = rss_growth.sample(i);
        if (csv.is_open() && (i + 1) % 50 == 0) {
            const struct mallinfo2 mi = mallinfo2();  // what malloc hands out, beside what the kernel maps
            constexpr double MB = 1048576.0;
            csv << i + 1 << "," << double(rss) / MB << "," << double(mi.uordblks + mi.hblkhd) / MB << ","
                << double(mi.arena) / MB << "," << double(mi.fordblks) / MB << "\n";
        }
    }
    EXPECT_EQ(failed_evaluations, 0);
    const double growth_mb = rss_growth.growth_mb();
    rss_growth.print("soak (evaluations)", total);
    if (!test::kAddressSanitizer) {
        // 4 MB over 1500 evaluations: a retention of 3 KB per evaluation fails (a fresh TBB arena per
        // evaluation kept 6 KB each, core/parallel.h).
        EXPECT_LT(growth_mb, 4.0) << "resident memory kept growing after the warm-up";
    }
}
