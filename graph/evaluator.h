// matgraph — graph/evaluator.h
// Pull evaluation with a result cache. Only the nodes the requested outputs need run; a node's cache key is
// the hash of its type, its parameters (path parameters include the file's size and mtime) and the keys of
// its inputs, so after one parameter changes only the nodes downstream of it run again. Independent branches
// run in parallel; kernels are deterministic, so results do not depend on the thread count.
#pragma once

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <mutex>
#include <string>
#include <vector>

#include "graph/document.h"

namespace matgraph {

/// What happened to one node in one evaluation.
struct NodeReport {
    std::string id;
    std::string type;
    double seconds = 0.0;  ///< kernel time (0 for a cache hit)
    bool cache_hit = false;
    bool ran = false;      ///< the kernel was called
    std::string error;     ///< "" on success; "skipped: ..." when an upstream node failed
};

/// The evaluation report: per-node times, cache hits and errors.
struct EvalReport {
    bool ok = false;
    bool cancelled = false;
    std::vector<std::string> errors;  ///< validation problems or node errors, each naming the node
    std::vector<NodeReport> nodes;    ///< in completion order
    int kernel_calls = 0;
    int cache_hits = 0;
    double seconds = 0.0;
    /// A human-readable table (one line per node).
    std::string summary() const;
};

/// Progress: called after each node finishes (from a worker thread; keep it cheap and thread-safe).
struct ProgressEvent {
    int done = 0;
    int total = 0;
    const NodeReport* node = nullptr;
};

struct EvalOptions {
    int threads = 0;  ///< 0 = all cores; 1 = serial
    std::function<void(const ProgressEvent&)> progress;
    const std::atomic<bool>* cancel = nullptr;  ///< set to true to stop before the next node starts
};

/// Values of the requested outputs, keyed "node.port".
using EvalResults = std::map<std::string, Value>;

namespace detail {
class EvalRun;
}

/// Evaluates graphs and keeps the results cache between calls. One evaluation at a time per evaluator.
class Evaluator {
public:
    explicit Evaluator(const Registry& reg = Registry::global());

    /// Evaluates `wanted` ("node.port" or a graph output name; empty = the document's named outputs, or every
    /// output of every node if it names none). Results are keyed by the names asked for (each once).
    /// Validates first and runs nothing if the graph is invalid. Sub-graph instances are inlined: their
    /// inner nodes appear in the report as "instance/inner".
    EvalReport evaluate(const GraphDocument& doc, const std::vector<std::string>& wanted, EvalResults& results,
                        const EvalOptions& options = {});

    void clear_cache();
    /// Entries (one per node result) and the bytes of the images they hold.
    size_t cache_size() const;
    size_t cache_bytes() const;
    /// A cache entry holds every output of one run of a node. After each evaluation the cache drops, least
    /// recently used first: a node's results beyond the newest `versions_per_node` (a slider drag makes one
    /// result per position, and only the latest few are wanted again; freeing the rest also lets the
    /// allocator reuse their memory instead of faulting in new pages, see graph/memory.h), then entries beyond
    /// `entries`, then entries until the images held fit in `bytes`. Defaults: 256 entries, 1 GiB, 4 versions.
    void set_cache_capacity(size_t entries) { capacity_ = entries; }
    void set_cache_byte_capacity(size_t bytes) { byte_capacity_ = bytes; }
    void set_cache_versions_per_node(size_t versions) { versions_per_node_ = std::max<size_t>(versions, 1); }

private:
    friend class detail::EvalRun;
    struct CacheEntry {
        std::map<std::string, Value> outputs;
        uint64_t last_use = 0;
        std::string node;  // "id type": the node the entry is a result of
        size_t bytes = 0;  // of the images among the outputs
    };
    void evict();  // the policy of set_cache_capacity; mutex_ held
    const Registry& reg_;
    mutable std::mutex mutex_;
    std::map<uint64_t, CacheEntry> cache_;
    uint64_t clock_ = 0;
    size_t capacity_ = 256;
    size_t byte_capacity_ = size_t(1) << 30;
    size_t versions_per_node_ = 4;
};

/// The one "run one node" path (CLI `matgraph node`, Python `run_node`): runs node type `type` on in-memory
/// inputs (a list input takes every value of its vector, others the single one; parameters connected
/// this way are checked like any connected parameter) with `params` (JSON, validated). Outputs land in
/// `out` by port name. Errors name the node by its type.
EvalReport run_node(const std::string& type, const std::map<std::string, std::vector<Value>>& inputs,
                    const nlohmann::json& params, EvalResults& out, const EvalOptions& options = {},
                    const Registry& reg = Registry::global(), const std::filesystem::path& base_dir = {});

/// Convenience: read a file, apply "node.param=value" settings, evaluate. Errors land in the report.
EvalReport evaluate_file(const std::filesystem::path& graph_file, const std::vector<std::string>& settings,
                         const std::vector<std::string>& wanted, EvalResults& results,
                         const EvalOptions& options = {});

}  // namespace matgraph
