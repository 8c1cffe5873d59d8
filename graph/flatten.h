// matgraph — graph/flatten.h
// Sub-graph instances inlined: every node of a sub-graph file becomes an ordinary node of one flat
// document (id "instance/inner"), so each inner node is cached and scheduled like any other. An interface
// parameter becomes a node "instance/@name" that outputs its value (set, connected, or the default) and
// checks it against the interface's declared range when it arrives.
#pragma once

#include <string>
#include <vector>

#include "graph/document.h"

namespace matgraph {

struct FlatGraph {
    GraphDocument doc;  ///< no sub-graph instances left
    /// Translates an output reference of the original document ("instance.port" of a sub-graph instance,
    /// or "node.port") into the flat document's reference; false when it names nothing.
    bool translate(const PortRef& ref, PortRef& out) const;
    std::map<std::string, PortRef> instance_outputs;  ///< "instance.port" -> flat reference
};

/// True when `doc` uses sub-graph types (else it can be evaluated as it is).
bool has_subgraphs(const GraphDocument& doc, const Registry& reg);

/// Inlines every sub-graph instance of a validated document, recursively.
void flatten_graph(const GraphDocument& doc, const Registry& reg, FlatGraph& out);

}  // namespace matgraph
