// matgraph merge PART.exr ... -o OUT.exr: joins the parts of a split render (render/trace/merge.h).
#include <cstdio>

#include "apps/cli.h"
#include "apps/output_check.h"
#include "render/trace/film.h"
#include "render/trace/merge.h"

namespace matgraph::cli {
namespace {

namespace trace = matgraph::render::trace;

const char* kUsage =
    "usage: matgraph merge PART.exr ... -o OUT.exr [--png FILE] [--quiet]\n"
    "\n"
    "Joins the parts of a render split with `matgraph render --tile X0,Y0,X1,Y1` and/or\n"
    "`--samples FIRST:COUNT`: tiles are placed in the full image, sample ranges are added through their "
    "exact\n"
    "sample sums, so the result is bit-identical to rendering the whole image at once. Every pixel must get\n"
    "each sample index from exactly one part; parts of different renders (full size, spp, scene or "
    "settings),\n"
    "overlapping parts and missing parts are refused, naming the file.\n"
    "\n"
    "options:\n"
    "  -o, --output FILE  the merged image (.exr keeps every channel; other extensions get the beauty)\n"
    "  --png FILE         also write a display-referred PNG\n"
    "  --quiet            no summary line\n";

int run_merge(const std::vector<std::string>& args) {
    std::string output, png, error;
    std::vector<std::string> inputs;
    bool quiet = false;
    for (size_t i = 0; i < args.size(); ++i) {
        const std::string& a = args[i];
        if (take_value(args, i, "-o", output, error) || take_value(args, i, "--output", output, error) ||
            take_value(args, i, "--png", png, error)) {
        } else if (a == "--quiet" || a == "-q") {
            quiet = true;
        } else if (!a.empty() && a[0] == '-') {
            return fail("merge", "unknown option '" + a + "' (see matgraph merge --help)", 2);
        } else {
            inputs.push_back(a);
        }
        if (!error.empty()) return fail("merge", error, 2);
    }
    if (inputs.empty()) return fail("merge", "needs at least one PART.exr (see matgraph merge --help)", 2);
    if (output.empty()) return fail("merge", "needs -o OUT.exr", 2);
    {
        std::vector<PlannedOutput> outs{{"-o", output, PlannedOutput::Kind::image}};
        if (!png.empty()) outs.push_back({"--png", png, PlannedOutput::Kind::image});
        if (!check_outputs(outs, inputs, error)) return fail("merge", error, 2);
    }
    std::vector<trace::RenderPart> parts(inputs.size());
    for (size_t i = 0; i < inputs.size(); ++i)
        if (!trace::read_render_part(inputs[i], parts[i], error)) return fail("merge", error);
    trace::RenderResult merged;
    if (!trace::merge_render_parts(parts, merged, error)) return fail("merge", error);
    parts.clear();  // the sums of every part are no longer needed
    if (!trace::write_render(merged, output, error)) return fail("merge", error);
    if (!png.empty() && !trace::write_display(merged, png, error)) return fail("merge", error);
    if (!quiet)
        std::fprintf(stderr, "%s: %dx%d, %d spp from %zu parts (%.2f s of rendering)\n", output.c_str(),
                     merged.width, merged.height, merged.spp_total, inputs.size(), merged.seconds);
    return 0;
}

const SubcommandRegistrar reg({"merge", "join the tiles and sample ranges of a split render into one EXR",
                               kUsage, run_merge});

}  // namespace
}  // namespace matgraph::cli
