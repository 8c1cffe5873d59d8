import React, { useCallback, useEffect, useMemo, useState } from 'react';
import { ReactFlow, Background, Controls, Handle, Position, applyNodeChanges } from '@xyflow/react';
import '@xyflow/react/dist/style.css';
import ParamField from './ParamField.jsx';

// The served graph, edited through the server's GraphEditor: every change is one POST /api/graph, checked
// there against the declarations, so the page never holds a graph the server would refuse.

// "node.port" (the port is what follows the last '.'), or null for an interface reference ("@x").
function splitRef(ref) {
  if (typeof ref !== 'string' || ref.startsWith('@')) return null;
  const dot = ref.lastIndexOf('.');
  return dot > 0 ? { node: ref.slice(0, dot), port: ref.slice(dot + 1) } : null;
}

function sourcesOf(binding) {
  return (Array.isArray(binding) ? binding : [binding]).map(splitRef).filter(Boolean);
}

// Columns by depth from the sources, for nodes the file gives no position.
function autoLayout(doc) {
  const depth = {};
  const visit = (id, seen = new Set()) => {
    if (depth[id] !== undefined) return depth[id];
    if (seen.has(id)) return 0;
    seen.add(id);
    const n = doc.nodes[id];
    let d = 0;
    for (const b of Object.values(n?.inputs || {}))
      for (const s of sourcesOf(b)) if (doc.nodes[s.node]) d = Math.max(d, visit(s.node, seen) + 1);
    depth[id] = d;
    return d;
  };
  const rows = {};
  const pos = {};
  for (const id of Object.keys(doc.nodes)) {
    const d = visit(id);
    rows[d] = (rows[d] || 0) + 1;
    pos[id] = { x: 20 + d * 340, y: 20 + (rows[d] - 1) * 260 };
  }
  return pos;
}

function timing(evaluation, id) {
  const nodes = evaluation?.nodes || {};
  let seconds = 0;
  let ran = false;
  let error = '';
  let seen = false;
  for (const [k, r] of Object.entries(nodes)) {
    if (k !== id && !k.startsWith(`${id}/`)) continue;
    seen = true;
    seconds += r.seconds || 0;
    ran = ran || !r.cache_hit;
    if (r.error && !r.error.startsWith('skipped')) error = r.error;
  }
  return { seen, seconds, ran, error };
}

// A node card: its ports and connectable parameters as handles, each unconnected parameter as a control.
function GraphNode({ id, data }) {
  const { node, decl, evaluation, onParam, onReset } = data;
  const t = timing(evaluation, id);
  const inputs = node.inputs || {};
  const params = node.params || {};
  return (
    <div className={`node-card${t.error ? ' failed' : ''}`} data-testid={`node-${id}`}>
      <div className="node-title" title={decl?.doc}>
        {id} <span className="node-type">{node.type}</span>
      </div>
      <div className="node-status">
        {t.error ? <span className="error">{t.error}</span>
          : t.seen ? `${t.ran ? 'ran' : 'cached'} · ${(t.seconds * 1000).toFixed(1)} ms` : 'not needed for the preview'}
      </div>
      {!decl && <div className="error">unknown type</div>}
      {decl?.inputs.map((p) => (
        <div className="port in" key={`i-${p.name}`} title={p.doc}>
          <Handle type="target" position={Position.Left} id={`in:${p.name}`} />
          {p.name} <span className="ptype">{p.type}{p.list ? '[]' : ''}</span>
          {inputs[p.name] && <span className="src">← {[].concat(inputs[p.name]).join(', ')}</span>}
        </div>
      ))}
      {decl?.params.map((p) => (
        <div className="port param-row" key={`p-${p.name}`}>
          <Handle type="target" position={Position.Left} id={`in:${p.name}`} />
          {inputs[p.name] ? (
            <div className="param connected" title={p.doc}>
              <span className="name">{p.name}</span>
              <span className="src">← {[].concat(inputs[p.name]).join(', ')}</span>
            </div>
          ) : (
            <div className="param-with-reset">
              <ParamField node={id} decl={p} value={params[p.name] ?? p.default}
                          onChange={(v) => onParam(id, p.name, v)} />
              {params[p.name] !== undefined && (
                <button className="reset nodrag" title="back to the default" onClick={() => onReset(id, p.name)}>↺</button>
              )}
            </div>
          )}
        </div>
      ))}
      {decl?.outputs.map((p) => (
        <div className="port out" key={`o-${p.name}`} title={p.doc}>
          {p.name} <span className="ptype">{p.type}</span>
          <Handle type="source" position={Position.Right} id={`out:${p.name}`} />
        </div>
      ))}
    </div>
  );
}

const nodeTypes = { graphNode: GraphNode };

function GraphEditor({ graph, types, onEdit, onParam }) {
  const doc = graph.document;
  const decls = useMemo(() => Object.fromEntries(types.map((t) => [t.type, t])), [types]);
  const onReset = useCallback((node, param) => onEdit({ op: 'reset_param', node, param }), [onEdit]);
  const [rfNodes, setRfNodes] = useState([]);

  // The document is the truth; positions come from each node's "ui" (saved in the file) or the layout.
  useEffect(() => {
    const auto = autoLayout(doc);
    setRfNodes((prev) => {
      const old = Object.fromEntries(prev.map((n) => [n.id, n]));
      return Object.entries(doc.nodes).map(([id, node]) => ({
        id,
        type: 'graphNode',
        position: node.ui && Number.isFinite(node.ui.x) ? { x: node.ui.x, y: node.ui.y } : old[id]?.position || auto[id],
        selected: old[id]?.selected || false,
        data: { node, decl: decls[node.type], evaluation: graph.evaluation, onParam, onReset },
      }));
    });
  }, [doc, decls, graph.evaluation, onParam, onReset]);

  const edges = useMemo(() => {
    const out = [];
    for (const [id, node] of Object.entries(doc.nodes)) {
      for (const [input, binding] of Object.entries(node.inputs || {})) {
        sourcesOf(binding).forEach((s, k) => {
          if (!doc.nodes[s.node]) return;
          out.push({ id: `${s.node}.${s.port}->${id}.${input}#${k}`, source: s.node, sourceHandle: `out:${s.port}`,
            target: id, targetHandle: `in:${input}`, data: { node: id, input, index: Array.isArray(binding) ? k : -1 } });
        });
      }
    }
    return out;
  }, [doc]);

  // Removals wait for the server (onNodesDelete / onEdgesDelete); moves and selection are the page's own.
  const onNodesChange = useCallback((changes) => setRfNodes((ns) => applyNodeChanges(
    changes.filter((c) => c.type !== 'remove'), ns)), []);
  const [selectedEdges, setSelectedEdges] = useState(new Set());
  const onEdgesChange = useCallback((changes) => setSelectedEdges((sel) => {
    const next = new Set(sel);
    for (const c of changes) if (c.type === 'select') (c.selected ? next.add(c.id) : next.delete(c.id));
    return next;
  }), []);
  const shownEdges = useMemo(() => edges.map((e) => ({ ...e, selected: selectedEdges.has(e.id) })), [edges, selectedEdges]);
  const onNodeDragStop = useCallback((_, node) => onEdit({ op: 'set_ui', id: node.id,
    ui: { x: Math.round(node.position.x), y: Math.round(node.position.y) } }), [onEdit]);
  const onConnect = useCallback((c) => onEdit({ op: 'connect', from: `${c.source}.${c.sourceHandle.slice(4)}`,
    node: c.target, input: c.targetHandle.slice(3) }), [onEdit]);
  const onEdgesDelete = useCallback(async (es) => {
    // List elements from the last, so the indices of the others stay right.
    for (const e of [...es].sort((a, b) => b.data.index - a.data.index))
      await onEdit({ op: 'disconnect', node: e.data.node, input: e.data.input, index: e.data.index });
  }, [onEdit]);
  const onNodesDelete = useCallback(async (ns) => {
    for (const n of ns) await onEdit({ op: 'remove_node', id: n.id });
  }, [onEdit]);

  const [newType, setNewType] = useState('');
  const categories = useMemo(() => {
    const byCat = {};
    for (const t of types) (byCat[t.category] = byCat[t.category] || []).push(t.type);
    return Object.entries(byCat).sort();
  }, [types]);
  // A new node goes below everything, at the left, where it covers nothing.
  const add = () => {
    if (!newType) return;
    const bottom = rfNodes.reduce((y, n) => Math.max(y, n.position.y + (n.measured?.height || 200)), 0);
    onEdit({ op: 'add_node', type: newType, ui: { x: 20, y: Math.round(bottom + 30) } });
  };

  return (
    <div className="graph-editor">
      <div className="graph-tools">
        <select data-testid="add-type" value={newType} onChange={(e) => setNewType(e.target.value)}>
          <option value="">add a node…</option>
          {categories.map(([cat, names]) => (
            <optgroup key={cat} label={cat}>
              {names.map((n) => <option key={n} value={n} title={decls[n]?.doc}>{n}</option>)}
            </optgroup>
          ))}
        </select>
        <button data-testid="add-node" onClick={add} disabled={!newType}>Add</button>
        <button data-testid="undo" onClick={() => onEdit({ op: 'undo' })} disabled={!graph.can_undo}>Undo</button>
        <button data-testid="redo" onClick={() => onEdit({ op: 'redo' })} disabled={!graph.can_redo}>Redo</button>
        <span className="caption">
          shows <b>{graph.material_output}</b>
          {graph.evaluation?.seconds !== undefined && ` · last run ${(graph.evaluation.seconds * 1000).toFixed(0)} ms,
            ${graph.evaluation.kernel_calls} ran, ${graph.evaluation.cache_hits} cached`}
          {' '}· drag from an output to an input to connect; select and press Delete to remove
        </span>
        {graph.problems?.length > 0 && <span className="error">{graph.problems[0]}</span>}
      </div>
      <div className="graph big" data-testid="graph">
        <ReactFlow nodes={rfNodes} edges={shownEdges} nodeTypes={nodeTypes} onNodesChange={onNodesChange}
                   onEdgesChange={onEdgesChange}
                   onNodeDragStop={onNodeDragStop} onConnect={onConnect} onEdgesDelete={onEdgesDelete}
                   onNodesDelete={onNodesDelete} deleteKeyCode={['Delete', 'Backspace']} fitView minZoom={0.15}
                   proOptions={{ hideAttribution: true }}>
          <Background />
          <Controls showInteractive={false} />
        </ReactFlow>
      </div>
    </div>
  );
}

// Memoised: a light drag re-renders the page at pointer rate, and this panel's props do not change then.
export default React.memo(GraphEditor);
