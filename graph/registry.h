// matgraph — graph/registry.h
// Node declarations by type name, and plug-in loading from MATGRAPH_PLUGIN_PATH.
#pragma once

#include <filesystem>
#include <functional>
#include <map>
#include <mutex>
#include <string>
#include <vector>

#include "graph/node.h"

namespace matgraph {

/// All known node types. Thread-safe; declarations are immutable once added.
class Registry {
public:
    /// The process-wide registry that static registrars and plug-ins fill.
    static Registry& global();

    /// Adds a declaration. A duplicate type name or a declaration without kernel is programmer misuse
    /// (std::logic_error).
    void add(NodeDecl decl);
    /// The declaration of `type_name`, or nullptr.
    const NodeDecl* find(const std::string& type_name) const;
    /// Every type name, sorted.
    std::vector<std::string> type_names() const;

    /// Loads every shared library (*.so) and every graph node (*.graph.json) in the ':'-separated folders of MATGRAPH_PLUGIN_PATH (or the
    /// given list). Each plug-in exports `extern "C" void matgraph_register_plugin(matgraph::Registry&)`.
    /// Returns false and fills `errors` (naming the file) for each plug-in that could not be loaded;
    /// the others stay loaded. Loading the same file twice is a no-op.
    bool load_plugins(const std::string& search_path, std::vector<std::string>& errors);
    bool load_plugins_from_env(std::vector<std::string>& errors);
    /// Adds the node type defined by a graph file with an "interface" block, named after the file
    /// (NAME.graph.json -> NAME). load_plugins calls it for every such file in the plug-in folders.
    bool load_graph_node(const std::filesystem::path& file, std::vector<std::string>& errors);

private:
    Registry() = default;
    mutable std::mutex mutex_;
    std::map<std::string, std::unique_ptr<NodeDecl>> decls_;
    std::vector<std::string> loaded_plugins_;
};

/// Registers a node declaration at static-initialisation time. Use one per node, in the node's file:
///   static const matgraph::NodeRegistrar reg([] { return NodeDecl("name", "category", "doc")...; });
/// or, equivalently, with the declaration itself: `NodeRegistrar reg(NodeDecl(...).input(...)...);`
struct NodeRegistrar {
    explicit NodeRegistrar(const std::function<NodeDecl()>& make) { Registry::global().add(make()); }
    explicit NodeRegistrar(NodeDecl decl) { Registry::global().add(std::move(decl)); }
};

/// The symbol a plug-in library exports.
#define MATGRAPH_PLUGIN_ENTRY extern "C" __attribute__((visibility("default"))) void matgraph_register_plugin

}  // namespace matgraph
