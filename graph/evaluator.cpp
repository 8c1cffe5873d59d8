#include "graph/evaluator.h"

#include "graph/flatten.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <set>

#include <tbb/task_arena.h>

#include "core/parallel.h"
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

size_t image_bytes(const std::map<std::string, Value>& outputs) {
    size_t total = 0;
    for (const auto& [port, v] : outputs)
        if (const OIIO::ImageBuf* img = v.get<OIIO::ImageBuf>()) total += size_t(img->spec().image_bytes());
    return total;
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

namespace detail {

// One evaluation, in phases: resolve the wanted outputs, key every node, pull what must run, run it.
class EvalRun {
public:
    EvalRun(Evaluator& ev, const Registry& reg, const GraphDocument& doc, const EvalOptions& options,
            EvalReport& report)
        : ev_(ev), reg_(reg), doc_(doc), options_(options), report_(report) {}

    // Phase 1: requested names ("node.port" or graph output names of the original document) -> flat refs.
    bool resolve_wanted(const std::vector<std::string>& wanted_in, const FlatGraph* flat,
                        const GraphDocument& original) {
        auto add = [&](const std::string& name, const PortRef& r) {
            PortRef t = r;
            if (flat && !flat->translate(r, t)) return false;
            auto n = doc_.nodes.find(t.node);
            if (n == doc_.nodes.end() || output_type(doc_, n->second, t.port, reg_).empty()) return false;
            wanted_.push_back({name, t});
            return true;
        };
        for (const auto& w : wanted_in) {
            PortRef r;
            if (auto it = original.outputs.find(w); it != original.outputs.end()) r = it->second;
            else if (!parse_port_ref(w, r) || r.is_interface()) {
                report_.errors.push_back("requested output '" + w + "': expects node.port or a graph output name");
                continue;
            }
            if (!add(w, r)) report_.errors.push_back("requested output '" + w + "': no such node output");
        }
        if (wanted_in.empty()) {
            for (const auto& [name, r] : original.outputs) add(name, r);
            if (wanted_.empty())
                for (const auto& id : original.order)
                    for (const auto& o : original.find_decl(original.nodes.at(id).type, reg_)->outputs)
                        add(id + "." + o.name, {id, o.name});
        }
        return report_.errors.empty();
    }

    // Phase 2: cache keys, bottom-up. A node whose key depends on a file named by a connected path
    // parameter (or on such a node) is "dynamic": its key is completed when its inputs have arrived.
    void compute_keys() {
        for (const auto& id : doc_.order) key_of(id);
    }

    // Phase 3: walk up from the wanted outputs, stopping at cache hits (never at dynamic nodes).
    void pull() {
        std::lock_guard lock(ev_.mutex_);
        for (const auto& w : wanted_) pull_node(w.second.node);
    }

    // Phase 4: run the pulled nodes, independent ones in parallel.
    void run(int threads) {
        for (const auto& id : to_run_) {
            std::set<std::string> ups;
            for (const auto& [port, b] : doc_.nodes.at(id).inputs)
                for (const auto& r : b.sources)
                    if (to_run_.count(r.node)) ups.insert(r.node);
            pending_[id] = int(ups.size());
            for (const auto& u : ups) dependents_[u].push_back(id);
        }
        total_ = int(to_run_.size()) + report_.cache_hits;
        done_ = report_.cache_hits;
        // Snapshot the initially ready nodes before any task runs: finished tasks decrement `pending_`
        // concurrently, and reading it while spawning would schedule a node twice.
        std::vector<std::string> initial;
        for (const auto& [id, count] : pending_)
            if (count == 0) initial.push_back(id);
        // Isolated: a node that evaluates a graph itself (run_node, a Python node) waits only on its own
        // tasks, never on the outer evaluation's.
        shared_task_arena(threads).execute([&] {
            tbb::this_task_arena::isolate([&] {
                for (const auto& id : initial) group_.run([this, id] { run_node(id); });
                group_.wait();
            });
        });
    }

    void collect(EvalResults& results) const {
        for (const auto& [name, ref] : wanted_) {
            auto n = outputs_.find(ref.node);
            if (n == outputs_.end()) continue;
            auto v = n->second.find(ref.port);
            if (v != n->second.end()) results[name] = v->second;
        }
    }

private:
    uint64_t key_of(const std::string& id) {
        if (auto it = keys_.find(id); it != keys_.end()) return it->second;
        const NodeInstance& n = doc_.nodes.at(id);
        Hasher hs;
        hs.str(n.type);
        bool dynamic = false;
        if (!n.held.empty()) {
            hs.u64(n.held_serial);
        } else {
            const NodeDecl& d = *doc_.find_decl(n.type, reg_);
            for (const auto& p : d.params) {  // declaration order, defaults applied: a canonical form
                hs.str(p.name);
                if (n.inputs.count(p.name)) {  // connected: the source's key stands for the value
                    dynamic = dynamic || p.type == params::path;
                    continue;
                }
                const json& v = n.params.contains(p.name) ? n.params[p.name] : p.default_value;
                hs.str(v.dump());
                if (p.type == params::path && v.is_string() && !v.get<std::string>().empty())
                    hash_path(hs, v.get<std::string>(), n);
            }
        }
        for (const auto& [port, b] : n.inputs) {
            hs.str(port);
            for (const auto& ref : b.sources) {
                hs.str(ref.port);
                hs.u64(key_of(ref.node));
                dynamic = dynamic || dynamic_.count(ref.node);
            }
        }
        if (dynamic) dynamic_.insert(id);
        return keys_[id] = hs.done();
    }

    void hash_path(Hasher& hs, const std::string& value, const NodeInstance& n) const {
        std::filesystem::path path(value);
        const auto& base = n.base_dir.empty() ? doc_.base_dir : n.base_dir;
        if (path.is_relative() && !base.empty()) path = base / path;
        hs.str(path.lexically_normal().string());
        hash_file_state(hs, path);
    }

    // ev_.mutex_ held.
    void pull_node(const std::string& id) {
        if (to_run_.count(id) || outputs_.count(id)) return;
        const NodeInstance& n = doc_.nodes.at(id);
        if (!n.held.empty()) {
            outputs_[id] = {{n.type == "held" ? "value" : "image", n.held}};
            final_keys_[id] = keys_.at(id);
            return;
        }
        if (!dynamic_.count(id)) {
            auto hit = ev_.cache_.find(keys_.at(id));
            if (hit != ev_.cache_.end()) {
                hit->second.last_use = ++ev_.clock_;
                outputs_[id] = hit->second.outputs;
                final_keys_[id] = keys_.at(id);
                record_hit(id);
                return;
            }
        }
        to_run_.insert(id);
        for (const auto& [port, b] : n.inputs)
            for (const auto& r : b.sources) pull_node(r.node);
    }

    void record_hit(const std::string& id) {
        NodeReport r;
        r.id = id;
        r.type = doc_.nodes.at(id).type;
        r.cache_hit = true;
        report_.nodes.push_back(r);
        ++report_.cache_hits;
    }

    // Gathers the inputs of `id` (ports as values, connected parameters into `params`); "" or an error.
    std::string gather(const NodeInstance& inst, const NodeDecl& decl, std::map<std::string, std::vector<Value>>& ins,
                       json& params, Hasher& dyn) {
        std::lock_guard lock(state_);
        for (const auto& [name, b] : inst.inputs) {
            std::vector<Value> values;
            for (const auto& ref : b.sources) {
                if (failed_.count(ref.node)) return "skipped: upstream node '" + ref.node + "' failed";
                const auto& o = outputs_[ref.node];
                auto v = o.find(ref.port);
                values.push_back(v != o.end() ? v->second : Value());
                dyn.u64(final_keys_[ref.node]);
            }
            const ParamDecl* pd = decl.find_input(name) ? nullptr : decl.find_param(name);
            if (!pd) {
                ins[name] = std::move(values);
                continue;
            }
            json j;
            const std::string why = values.empty() ? "no value arrived" : param_json_from_value(*pd, values.front(), j);
            if (!why.empty()) return "parameter '" + name + "' (connected to '" + b.sources.front().str() + "'): " + why;
            if (pd->type == params::path && !j.get<std::string>().empty()) hash_path(dyn, j.get<std::string>(), inst);
            params[name] = std::move(j);
        }
        return "";
    }

    bool run_kernel(const NodeDecl& decl, const std::string& id, std::map<std::string, std::vector<Value>> ins,
                    const json& params, const NodeInstance& inst, NodeReport& r, std::map<std::string, Value>& outs) {
        const auto& base = inst.base_dir.empty() ? doc_.base_dir : inst.base_dir;
        NodeContext ctx(decl, id, std::move(ins), params, base, options_.cancel);
        const auto k0 = std::chrono::steady_clock::now();
        bool ok = false;
        try {
            ok = decl.kernel(ctx);
            if (!ok && ctx.error().empty()) ctx.fail("failed without a message");
        } catch (const std::exception& e) {
            ok = false;
            ctx.fail(std::string("internal error: ") + e.what());
        }
        r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - k0).count();
        r.ran = true;
        for (const auto& o : decl.outputs) {
            if (!ok) break;
            auto it = ctx.outputs().find(o.name);
            if (it == ctx.outputs().end() || it->second.empty())
                ok = ctx.fail("kernel did not set output '" + o.name + "'");
            else if (it->second.type() != o.type)
                ok = ctx.fail("output '" + o.name + "' is " + it->second.type() + ", declared " + o.type);
        }
        if (ok) outs = std::move(ctx.outputs());
        else r.error = ctx.error();
        return ok;
    }

    void run_node(const std::string& id) {
        const NodeInstance& inst = doc_.nodes.at(id);
        const NodeDecl& decl = *doc_.find_decl(inst.type, reg_);
        NodeReport r;
        r.id = id;
        r.type = inst.type;
        std::map<std::string, std::vector<Value>> ins;
        json params = inst.params;
        Hasher dyn;
        dyn.u64(keys_.at(id));
        r.error = gather(inst, decl, ins, params, dyn);
        const bool cancelled = options_.cancel && options_.cancel->load();
        const uint64_t key = dynamic_.count(id) ? dyn.done() : keys_.at(id);
        bool ok = false;
        std::map<std::string, Value> outs;
        if (r.error.empty() && cancelled) {
            r.error = "skipped: cancelled";
        } else if (r.error.empty() && dynamic_.count(id) && cached(key, outs)) {
            r.cache_hit = ok = true;
        } else if (r.error.empty()) {
            ok = run_kernel(decl, id, std::move(ins), params, inst, r, outs);
            if (ok) {
                std::lock_guard lock(ev_.mutex_);
                ev_.cache_[key] = Evaluator::CacheEntry{outs, ++ev_.clock_, id + " " + inst.type, image_bytes(outs)};
            }
        }
        finish(id, inst, r, ok, cancelled, key, std::move(outs));
    }

    bool cached(uint64_t key, std::map<std::string, Value>& outs) {
        std::lock_guard lock(ev_.mutex_);
        auto hit = ev_.cache_.find(key);
        if (hit == ev_.cache_.end()) return false;
        hit->second.last_use = ++ev_.clock_;
        outs = hit->second.outputs;
        return true;
    }

    void finish(const std::string& id, const NodeInstance& inst, NodeReport& r, bool ok, bool cancelled,
                uint64_t key, std::map<std::string, Value> outs) {
        std::vector<std::string> ready;
        {
            std::lock_guard lock(state_);
            if (r.ran) ++report_.kernel_calls;
            if (r.cache_hit) ++report_.cache_hits;
            if (ok) {
                outputs_[id] = std::move(outs);
                final_keys_[id] = key;
            } else {
                failed_.insert(id);
                if (r.error.rfind("skipped:", 0) != 0)
                    report_.errors.push_back("node '" + id + "' (" + inst.type + "): " + r.error);
                if (cancelled) report_.cancelled = true;
            }
            report_.nodes.push_back(r);
            ProgressEvent ev;
            ev.done = ++done_;
            ev.total = total_;
            ev.node = &report_.nodes.back();
            for (const auto& dep : dependents_[id])
                if (--pending_[dep] == 0) ready.push_back(dep);
            if (options_.progress) options_.progress(ev);
        }
        for (const auto& dep : ready) group_.run([this, dep] { run_node(dep); });
    }

    Evaluator& ev_;
    const Registry& reg_;
    const GraphDocument& doc_;
    const EvalOptions& options_;
    EvalReport& report_;
    std::vector<std::pair<std::string, PortRef>> wanted_;
    std::map<std::string, uint64_t> keys_;
    std::set<std::string> dynamic_;
    std::set<std::string> to_run_;
    std::mutex state_;  // guards everything below during phase 4
    std::map<std::string, std::map<std::string, Value>> outputs_;
    std::map<std::string, uint64_t> final_keys_;
    std::set<std::string> failed_;
    std::map<std::string, int> pending_;
    std::map<std::string, std::vector<std::string>> dependents_;
    int total_ = 0, done_ = 0;
    tbb::task_group group_;
};

}  // namespace detail

EvalReport Evaluator::evaluate(const GraphDocument& doc_in, const std::vector<std::string>& wanted,
                               EvalResults& results, const EvalOptions& options) {
    const auto t0 = std::chrono::steady_clock::now();
    EvalReport report;
    report.errors = validate_graph(doc_in, reg_);
    if (!report.errors.empty()) return report;
    // Sub-graphs are inlined, so their inner nodes cache and run in parallel like any other node.
    std::unique_ptr<FlatGraph> flat;
    if (has_subgraphs(doc_in, reg_)) {
        flat = std::make_unique<FlatGraph>();
        flatten_graph(doc_in, reg_, *flat);
    }
    const GraphDocument& doc = flat ? flat->doc : doc_in;
    detail::EvalRun run(*this, reg_, doc, options, report);
    if (!run.resolve_wanted(wanted, flat.get(), doc_in)) return report;
    run.compute_keys();
    run.pull();
    // More threads than cores only adds contention (and TBB caps workers anyway).
    const int cores = tbb::this_task_arena::max_concurrency();
    run.run(options.threads > 0 ? std::min(options.threads, cores) : cores);
    {
        std::lock_guard lock(mutex_);
        evict();
    }
    run.collect(results);
    report.ok = report.errors.empty() && !report.cancelled;
    report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return report;
}

EvalReport run_node(const std::string& type, const std::map<std::string, std::vector<Value>>& inputs,
                    const json& params, EvalResults& out, const EvalOptions& options, const Registry& reg,
                    const std::filesystem::path& base_dir) {
    GraphDocument doc;
    doc.base_dir = base_dir;
    const NodeDecl* decl = reg.find(type);
    EvalReport report;
    if (!decl) {
        report.errors.push_back("unknown node type '" + type + "'");
        return report;
    }
    NodeInstance& node = doc.add_node(type, type);
    node.params = params.is_null() ? json::object() : params;
    for (const auto& [port, values] : inputs) {
        const PortDecl* in = decl->find_input(port);
        for (size_t k = 0; k < values.size(); ++k) {
            const std::string id = port + (in && in->list ? "[" + std::to_string(k) + "]" : "");
            doc.add_held_value(id, values[k]);
            doc.connect(id + ".value", type, port, in && in->list);
        }
    }
    std::vector<std::string> wanted;
    for (const auto& o : decl->outputs) wanted.push_back(type + "." + o.name);
    Evaluator ev(reg);
    EvalResults results;
    report = ev.evaluate(doc, wanted, results, options);
    for (const auto& o : decl->outputs)
        if (auto it = results.find(type + "." + o.name); it != results.end()) out[o.name] = it->second;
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
