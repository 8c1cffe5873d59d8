#include "graph/evaluator.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <set>

#include <tbb/task_arena.h>
#include <tbb/task_group.h>

namespace matgraph {

using nlohmann::json;

namespace {

// 64-bit FNV-1a, then a final mix: keys only need to be stable within a process and collision-free in practice.
struct Hasher {
    uint64_t h = 1469598103934665603ull;
    void bytes(const void* p, size_t n) {
        const auto* c = static_cast<const unsigned char*>(p);
        for (size_t i = 0; i < n; ++i) {
            h ^= c[i];
            h *= 1099511628211ull;
        }
    }
    void str(const std::string& s) {
        const uint64_t n = s.size();
        bytes(&n, sizeof n);
        bytes(s.data(), s.size());
    }
    void u64(uint64_t v) { bytes(&v, sizeof v); }
    uint64_t done() const {
        uint64_t x = h;
        x ^= x >> 33;
        x *= 0xff51afd7ed558ccdull;
        x ^= x >> 33;
        return x;
    }
};

// A path parameter changes the result when its file changes: hash its size and modification time (for a
// folder, those of every entry), so editing a map in a paint program invalidates exactly the loaders of it.
void hash_file_state(Hasher& hs, const std::filesystem::path& p) {
    namespace fs = std::filesystem;
    std::error_code ec;
    auto one = [&](const fs::path& f) {
        hs.str(f.filename().string());
        const auto size = fs::file_size(f, ec);
        hs.u64(ec ? ~0ull : uint64_t(size));
        const auto t = fs::last_write_time(f, ec);
        hs.u64(ec ? 0 : uint64_t(t.time_since_epoch().count()));
    };
    if (fs::is_directory(p, ec)) {
        std::vector<fs::path> entries;
        for (const auto& e : fs::directory_iterator(p, ec)) entries.push_back(e.path());
        std::sort(entries.begin(), entries.end());
        for (const auto& e : entries) one(e);
    } else {
        one(p);
    }
}

std::string fmt_ms(double s) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%9.2f ms", s * 1e3);
    return buf;
}

}  // namespace

std::string EvalReport::summary() const {
    std::string out;
    for (const auto& n : nodes) {
        out += "  " + n.id + " (" + n.type + ")";
        out += std::string(std::max<size_t>(1, 36 - std::min<size_t>(36, n.id.size() + n.type.size())), ' ');
        out += n.cache_hit ? "   cached    " : fmt_ms(n.seconds);
        if (!n.error.empty()) out += "  " + n.error;
        out += "\n";
    }
    out += "  " + std::to_string(kernel_calls) + " node(s) ran, " + std::to_string(cache_hits) + " cached, " +
           fmt_ms(seconds) + " total" + (cancelled ? ", cancelled" : "") + "\n";
    return out;
}

Evaluator::Evaluator(const Registry& reg) : reg_(reg) {}

void Evaluator::clear_cache() {
    std::lock_guard lock(mutex_);
    cache_.clear();
}

size_t Evaluator::cache_size() const {
    std::lock_guard lock(mutex_);
    return cache_.size();
}

size_t Evaluator::cache_bytes() const {
    std::lock_guard lock(mutex_);
    size_t total = 0;
    for (const auto& [key, e] : cache_) total += e.bytes;
    return total;
}

namespace {
size_t image_bytes(const std::map<std::string, Value>& outputs) {
    size_t total = 0;
    for (const auto& [port, v] : outputs)
        if (const OIIO::ImageBuf* img = v.get<OIIO::ImageBuf>()) total += size_t(img->spec().image_bytes());
    return total;
}
}  // namespace

void Evaluator::evict() {
    using Iter = std::map<uint64_t, CacheEntry>::iterator;
    // Each node's older results beyond versions_per_node_.
    std::map<std::string, std::vector<Iter>> by_node;
    for (Iter it = cache_.begin(); it != cache_.end(); ++it) by_node[it->second.node].push_back(it);
    for (auto& [node, entries] : by_node) {
        if (entries.size() <= versions_per_node_) continue;
        std::sort(entries.begin(), entries.end(),
                  [](Iter a, Iter b) { return a->second.last_use > b->second.last_use; });
        for (size_t i = versions_per_node_; i < entries.size(); ++i) cache_.erase(entries[i]);
    }
    size_t bytes = 0;
    for (const auto& [key, e] : cache_) bytes += e.bytes;
    while (!cache_.empty() && (cache_.size() > capacity_ || bytes > byte_capacity_)) {
        const Iter oldest = std::min_element(cache_.begin(), cache_.end(), [](const auto& a, const auto& b) {
            return a.second.last_use < b.second.last_use;
        });
        bytes -= oldest->second.bytes;
        cache_.erase(oldest);
    }
}

EvalReport Evaluator::evaluate(const GraphDocument& doc, const std::vector<std::string>& wanted_in,
                               EvalResults& results, const EvalOptions& options) {
    using clock = std::chrono::steady_clock;
    const auto t0 = clock::now();
    EvalReport report;
    report.errors = validate_graph(doc, reg_);
    if (!report.errors.empty()) return report;

    // What to produce.
    std::vector<PortRef> wanted;
    for (const auto& w : wanted_in) {
        PortRef r;
        if (auto it = doc.outputs.find(w); it != doc.outputs.end()) r = it->second;  // a named graph output
        else if (!parse_port_ref(w, r)) {
            report.errors.push_back("requested output '" + w + "': expects node.port or a graph output name");
            continue;
        }
        auto n = doc.nodes.find(r.node);
        if (n == doc.nodes.end() || !reg_.find(n->second.type)->find_output(r.port)) {
            report.errors.push_back("requested output '" + w + "': no such node output");
            continue;
        }
        wanted.push_back(r);
    }
    if (wanted_in.empty()) {
        for (const auto& [name, r] : doc.outputs) wanted.push_back(r);
        if (wanted.empty())
            for (const auto& [id, n] : doc.nodes)
                for (const auto& o : reg_.find(n.type)->outputs) wanted.push_back({id, o.name});
    }
    if (!report.errors.empty()) return report;

    // Cache keys, bottom-up (the graph is acyclic: validated).
    std::map<std::string, uint64_t> keys;
    std::function<uint64_t(const std::string&)> key_of = [&](const std::string& id) -> uint64_t {
        if (auto it = keys.find(id); it != keys.end()) return it->second;
        const NodeInstance& n = doc.nodes.at(id);
        const NodeDecl& d = *reg_.find(n.type);
        Hasher hs;
        hs.str(n.type);
        for (const auto& p : d.params) {  // declaration order, defaults applied: a canonical form
            const json& v = n.params.contains(p.name) ? n.params[p.name] : p.default_value;
            hs.str(p.name);
            hs.str(v.dump());
            if (p.type == params::path && v.is_string() && !v.get<std::string>().empty()) {
                std::filesystem::path path(v.get<std::string>());
                if (path.is_relative() && !doc.base_dir.empty()) path = doc.base_dir / path;
                hs.str(path.lexically_normal().string());
                hash_file_state(hs, path);
            }
        }
        for (const auto& [port, ref] : n.inputs) {
            hs.str(port);
            hs.str(ref.port);
            hs.u64(key_of(ref.node));
        }
        return keys[id] = hs.done();
    };

    // Pull: walk up from the wanted outputs, stopping at cache hits.
    std::map<std::string, std::map<std::string, Value>> outputs;  // node id -> its outputs
    std::set<std::string> to_run;
    {
        std::lock_guard lock(mutex_);
        std::function<void(const std::string&)> pull = [&](const std::string& id) {
            if (to_run.count(id) || outputs.count(id)) return;
            auto hit = cache_.find(key_of(id));
            if (hit != cache_.end()) {
                hit->second.last_use = ++clock_;
                outputs[id] = hit->second.outputs;
                NodeReport r;
                r.id = id;
                r.type = doc.nodes.at(id).type;
                r.cache_hit = true;
                report.nodes.push_back(r);
                ++report.cache_hits;
                return;
            }
            to_run.insert(id);
            for (const auto& [port, ref] : doc.nodes.at(id).inputs) pull(ref.node);
        };
        for (const auto& w : wanted) pull(w.node);
    }

    // Dependencies among the nodes that must run.
    std::map<std::string, int> pending;
    std::map<std::string, std::vector<std::string>> dependents;
    for (const auto& id : to_run) {
        std::set<std::string> ups;
        for (const auto& [port, ref] : doc.nodes.at(id).inputs)
            if (to_run.count(ref.node)) ups.insert(ref.node);
        pending[id] = int(ups.size());
        for (const auto& u : ups) dependents[u].push_back(id);
    }

    std::mutex state;  // guards outputs, pending, failed, report
    std::set<std::string> failed;
    const int total = int(to_run.size()) + report.cache_hits;
    int done = report.cache_hits;
    tbb::task_group group;

    std::function<void(const std::string&)> run_node = [&](const std::string& id) {
        const NodeInstance& inst = doc.nodes.at(id);
        const NodeDecl& decl = *reg_.find(inst.type);
        NodeReport r;
        r.id = id;
        r.type = inst.type;
        std::map<std::string, Value> ins;
        std::string upstream_failure;
        {
            std::lock_guard lock(state);
            for (const auto& [port, ref] : inst.inputs) {
                if (failed.count(ref.node)) {
                    upstream_failure = ref.node;
                    break;
                }
                auto& o = outputs[ref.node];
                auto v = o.find(ref.port);
                if (v != o.end()) ins[port] = v->second;
            }
        }
        const bool cancelled = options.cancel && options.cancel->load();
        bool ok = false;
        std::map<std::string, Value> outs;
        if (!upstream_failure.empty()) {
            r.error = "skipped: upstream node '" + upstream_failure + "' failed";
        } else if (cancelled) {
            r.error = "skipped: cancelled";
        } else {
            NodeContext ctx(decl, id, std::move(ins), inst.params, doc.base_dir, options.cancel);
            const auto k0 = clock::now();
            try {
                ok = decl.kernel(ctx);
                if (!ok && ctx.error().empty()) ctx.fail("failed without a message");
            } catch (const std::exception& e) {
                ok = false;
                ctx.fail(std::string("internal error: ") + e.what());
            }
            r.seconds = std::chrono::duration<double>(clock::now() - k0).count();
            r.ran = true;
            if (ok) {
                for (const auto& o : decl.outputs) {
                    auto it = ctx.outputs().find(o.name);
                    if (it == ctx.outputs().end() || it->second.empty()) {
                        ok = false;
                        ctx.fail("kernel did not set output '" + o.name + "'");
                    } else if (it->second.type() != o.type) {
                        ok = false;
                        ctx.fail("output '" + o.name + "' is " + it->second.type() + ", declared " + o.type);
                    }
                }
            }
            if (ok) outs = std::move(ctx.outputs());
            else r.error = ctx.error();
        }
        std::vector<std::string> ready;
        ProgressEvent ev;
        {
            std::lock_guard lock(state);
            if (r.ran) ++report.kernel_calls;
            if (ok) {
                outputs[id] = outs;
            } else {
                failed.insert(id);
                if (r.error.rfind("skipped:", 0) != 0)
                    report.errors.push_back("node '" + id + "' (" + inst.type + "): " + r.error);
                if (cancelled) report.cancelled = true;
            }
            report.nodes.push_back(r);
            ev.done = ++done;
            ev.total = total;
            ev.node = &report.nodes.back();
            for (const auto& dep : dependents[id])
                if (--pending[dep] == 0) ready.push_back(dep);
            if (options.progress) options.progress(ev);
        }
        if (ok) {
            std::lock_guard lock(mutex_);
            cache_[keys.at(id)] = CacheEntry{outs, ++clock_, id + " " + inst.type, image_bytes(outs)};
        }
        for (const auto& dep : ready) group.run([&, dep] { run_node(dep); });
    };

    // More threads than cores only adds contention (and TBB caps workers anyway).
    const int cores = tbb::this_task_arena::max_concurrency();
    const int threads = options.threads > 0 ? std::min(options.threads, cores) : cores;
    tbb::task_arena arena(threads);
    // Snapshot the initially ready nodes before any task runs: finished tasks decrement `pending` concurrently,
    // and reading it while spawning would schedule a node twice (and its dependents before their inputs).
    std::vector<std::string> initial;
    for (const auto& [id, count] : pending)
        if (count == 0) initial.push_back(id);
    arena.execute([&] {
        for (const auto& id : initial) group.run([&, id] { run_node(id); });
        group.wait();
    });

    {
        std::lock_guard lock(mutex_);
        evict();
    }

    for (const auto& w : wanted) {
        auto n = outputs.find(w.node);
        if (n == outputs.end()) continue;
        auto v = n->second.find(w.port);
        if (v != n->second.end()) results[w.str()] = v->second;
    }
    for (const auto& [name, ref] : doc.outputs)
        if (results.count(ref.str())) results[name] = results[ref.str()];
    report.ok = report.errors.empty() && !report.cancelled;
    report.seconds = std::chrono::duration<double>(clock::now() - t0).count();
    return report;
}

EvalReport evaluate_file(const std::filesystem::path& graph_file, const std::vector<std::string>& settings,
                         const std::vector<std::string>& wanted, EvalResults& results, const EvalOptions& options) {
    EvalReport report;
    GraphDocument doc;
    std::string error;
    if (!read_graph(graph_file, doc, error)) {
        report.errors.push_back(error);
        return report;
    }
    for (const auto& s : settings) {
        if (!set_param_from_string(doc, s, error)) {
            report.errors.push_back(error);
            return report;
        }
    }
    Evaluator ev;
    return ev.evaluate(doc, wanted, results, options);
}

}  // namespace matgraph
