// matgraph — tests/support/soak.h: random parameter edits and the process's resident memory, for the
// load tests (tests/nodes/test_soak.cpp, tests/studio/test_graph_serve.cpp). Header-only: only the test
// binaries that link the graph library include it.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include <unistd.h>

#include <nlohmann/json.hpp>

#include "graph/document.h"
#include "support/test_support.h"

namespace matgraph::test {

/// The process's resident set size in bytes (0 if /proc is not readable).
inline size_t resident_bytes() {
    FILE* f = std::fopen("/proc/self/statm", "r");
    if (!f) return 0;
    unsigned long pages_total = 0, pages_resident = 0;
    const int n = std::fscanf(f, "%lu %lu", &pages_total, &pages_resident);
    std::fclose(f);
    return n == 2 ? size_t(pages_resident) * size_t(sysconf(_SC_PAGESIZE)) : 0;
}

/// Resident memory over a load test: the size once `warm_up` steps are done and the peak after them.
class ResidentGrowth {
public:
    explicit ResidentGrowth(int warm_up) : warm_up_(warm_up) {}
    /// Call after step `i` (from 0); returns the resident size it read.
    size_t sample(int i) {
        const size_t rss = resident_bytes();
        if (i + 1 == warm_up_) after_warm_up_ = rss;
        if (i + 1 > warm_up_) peak_after_ = std::max(peak_after_, rss);
        return rss;
    }
    /// Peak after the warm-up minus the size at its end, in MB.
    double growth_mb() const { return (double(peak_after_) - double(after_warm_up_)) / 1048576.0; }
    /// "RSS A MB after W, peak P MB after that (growth G MB)", for the test's log.
    void print(const char* what, int steps) const {
        std::printf("%s: %d steps, RSS %.1f MB after %d, peak %.1f MB after that (growth %.1f MB)\n", what, steps,
                    double(after_warm_up_) / 1048576.0, warm_up_, double(peak_after_) / 1048576.0, growth_mb());
    }

private:
    int warm_up_;
    size_t after_warm_up_ = 0, peak_after_ = 0;
};

/// One parameter edit: set `param` of `node` to `value`.
struct ParamEdit {
    std::string node, param;
    nlohmann::json value;
};

/// A random edit of a float, int, bool or enum parameter of a node of `doc` that is not connected, within
/// its declared range, centred on `doc`'s value: pass the document as loaded, not as edited, so values do
/// not drift away in a random walk. Ranges are narrowed around that value (at most 4x it, or +-10 where it
/// is 0; an unbounded positive parameter stays positive) so that sizes and radii stay at the scale a user
/// would drag them to: the load test is about memory over many edits, not one 16384-pixel blur.
inline bool random_param_edit(const GraphDocument& doc, std::mt19937& rng, ParamEdit& out) {
    std::vector<std::pair<const NodeInstance*, const ParamDecl*>> candidates;
    for (const auto& [id, node] : doc.nodes) {
        const NodeDecl* decl = doc.find_decl(node.type);
        if (!decl) continue;
        for (const auto& p : decl->params) {
            const bool editable = p.type == "float" || p.type == "int" || p.type == "bool" ||
                                  (p.type == "enum" && p.choices.size() > 1);
            if (editable && !node.inputs.count(p.name)) candidates.emplace_back(&node, &p);
        }
    }
    if (candidates.empty()) return false;
    const auto& [node, p] = candidates[std::uniform_int_distribution<size_t>(0, candidates.size() - 1)(rng)];
    out.node = node->id;
    out.param = p->name;
    if (p->type == "bool") {
        out.value = std::bernoulli_distribution(0.5)(rng);
    } else if (p->type == "enum") {
        out.value = p->choices[std::uniform_int_distribution<size_t>(0, p->choices.size() - 1)(rng)];
    } else {
        // Centred on the value the graph sets (else the declared default), as a user drags from there.
        const auto set = node->params.find(p->name);
        const nlohmann::json& centre = set != node->params.end() ? *set : p->default_value;
        const double def = centre.is_number() ? centre.get<double>() : 0.0;
        const double span = def != 0.0 ? 4.0 * std::abs(def) : 10.0;
        // An unbounded positive value (a value.float driving a depth) keeps its sign, as a slider from 0 would.
        const double unbounded_lo = def > 0.0 ? 0.0 : def - span;
        // (A bound of 1e6 or more, like value.float's +-1e9, says "unbounded".)
        const bool has_min = p->min && std::abs(*p->min) < 1e6;
        const double lo = std::max(has_min ? *p->min : unbounded_lo, def - span);
        const double hi = std::min(p->max.value_or(def + span), def + span);
        const double x = std::uniform_real_distribution<double>(lo, std::max(lo, hi))(rng);
        if (p->type == "int")
            out.value = int(std::lround(std::clamp(x, lo, hi)));
        else
            out.value = x;
    }
    return true;
}

}  // namespace matgraph::test
